"""Metrics on synthetic traces whose values are known in closed form."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pathbench.model.courses import build_course
from pathbench.sim import metrics
from pathbench.sim.trace import COLUMNS, Trace


def synthetic(n=2001, length=100.0, **cols):
    t = np.linspace(0.0, 40.0, n)
    s = np.linspace(0.0, length * 0.999, n)
    base = {k: np.zeros(n) for k in COLUMNS}
    base.update(t=t, s=s, dist=s, v=np.full(n, 2.5), v_ref=np.full(n, 2.5))
    base.update(cols)
    return Trace(base, meta={"status": "ok", "reason": "end of course reached"})


def test_cte_statistics():
    path = build_course("straight").path
    n = 4001
    s = np.linspace(0, 99.9, n)
    cte = 0.2 * np.sin(2 * math.pi * s / 10.0)  # ten whole periods
    m = metrics.compute(synthetic(n, cte=cte), path)
    assert m["rms_cte"] == pytest.approx(0.2 / math.sqrt(2), rel=1e-3)
    assert m["max_abs_cte"] == pytest.approx(0.2, rel=1e-4)
    assert m["mean_abs_cte"] == pytest.approx(0.4 / math.pi, rel=1e-3)
    assert m["completion"] == 1.0


def test_settle_distance_of_exponential_decay():
    path = build_course("straight").path
    n = 10001
    s = np.linspace(0, 99.9, n)
    cte = np.exp(-s / 5.0)  # |cte| = 0.1 at s = 5 ln 10
    m = metrics.compute(synthetic(n, cte=cte), path)
    assert m["settle_distance"] == pytest.approx(5 * math.log(10), abs=0.02)
    never = metrics.compute(synthetic(n, cte=np.full(n, 0.5)), path)
    assert math.isnan(never["settle_distance"])
    always = metrics.compute(synthetic(n, cte=np.full(n, 0.01)), path)
    assert always["settle_distance"] == 0.0


def test_steady_state_only_on_constant_curvature():
    circle = build_course("circle").path
    n = 2001
    s = np.linspace(0, circle.length - 0.1, n)
    cte = np.where(s > 0.5 * circle.length, -0.07, 0.3)
    m = metrics.compute(synthetic(n, length=circle.length, s=s, dist=s, cte=cte), circle)
    assert m["ss_cte"] == pytest.approx(-0.07)
    sine = build_course("sinusoid").path
    m = metrics.compute(synthetic(n, length=sine.length), sine)
    assert math.isnan(m["ss_cte"])


def test_rates_and_speed_error():
    path = build_course("straight").path
    n = 2001
    t = np.linspace(0.0, 40.0, n)
    steer = 0.05 * t  # constant rate 0.05 rad/s
    lat = 0.5 * t  # jerk 0.5 m/s³
    v = np.full(n, 3.0)
    m = metrics.compute(
        synthetic(n, t=t, steer=steer, lat_accel=lat, v=v, v_ref=np.full(n, 2.5)), path
    )
    assert m["rms_steer_rate"] == pytest.approx(0.05)
    assert m["rms_lat_jerk"] == pytest.approx(0.5)
    assert m["max_lat_accel"] == pytest.approx(20.0)
    assert m["rms_speed_error"] == pytest.approx(0.5)


def test_every_metric_declared_with_unit_and_description():
    required = {
        "rms_cte",
        "max_abs_cte",
        "mean_abs_cte",
        "ss_cte",
        "rms_heading_err",
        "settle_distance",
        "rms_steer_rate",
        "max_lat_accel",
        "rms_lat_jerk",
        "rms_speed_error",
        "completion",
        "ctrl_ms_mean",
        "ctrl_ms_p99",
    }
    assert required <= set(metrics.METRICS.names())
    for _, m in metrics.METRICS.items():
        assert m.unit and len(m.description) > 10


# ISO 2631-1 (1997) Table 3, W_d weighting factors (x 1000) at one-third-octave centres
ISO_WD = {0.5: 853, 0.8: 992, 1.0: 1011, 2.0: 890, 4.0: 512, 8.0: 253}


@pytest.mark.parametrize("f", sorted(ISO_WD))
def test_iso2631_wd_gain_matches_the_standard_table(f):
    assert metrics.iso2631_wd(np.array([f]))[0] == pytest.approx(ISO_WD[f] / 1000, rel=5e-3)


@pytest.mark.parametrize("f", [1.0, 2.0, 4.0, 8.0])
def test_weighted_rms_of_a_sine(f):
    """A 1 m/s² sine at f, sampled at the 50 Hz control rate: RMS x W_d(f)."""
    t = np.arange(0.0, 60.0, 0.02)
    a = np.sin(2 * math.pi * f * t)
    assert metrics.weighted_rms(t, a) == pytest.approx(ISO_WD[f] / 1000 / math.sqrt(2), rel=0.015)


def test_steady_cornering_is_weighted_out_and_irregular_time_is_resampled():
    path = build_course("straight").path
    n = 2001
    m = metrics.compute(synthetic(n, lat_accel=np.full(n, 2.0)), path)
    assert m["iso_wd_lat_accel"] < 1e-6
    assert m["lat_accel_p95"] == pytest.approx(2.0)
    rng = np.random.default_rng(0)
    t = np.sort(rng.uniform(0.0, 60.0, 3000))
    a = np.sin(2 * math.pi * 2.0 * t)
    assert metrics.weighted_rms(t, a) == pytest.approx(0.890 / math.sqrt(2), rel=0.03)


def test_steering_reversals():
    """A 1° road-wheel sine at 0.5 Hz for 40 s reverses at each of its 40 extrema; a
    0.05° dither (below the 0.125° gap) never counts."""
    path = build_course("straight").path
    n = 2001
    t = np.linspace(0.0, 40.0, n)
    steer = math.radians(1.0) * np.sin(2 * math.pi * 0.5 * t)
    m = metrics.compute(synthetic(n, steer=steer), path)
    assert metrics.count_reversals(steer, math.radians(0.125)) == 40
    assert m["steer_reversal_rate"] == pytest.approx(40 / (40 / 60))
    dither = math.radians(0.05) * np.sin(2 * math.pi * 3.0 * t)
    assert metrics.compute(synthetic(n, steer=dither), path)["steer_reversal_rate"] == 0.0


def test_time_beyond_lane_and_percentiles():
    path = build_course("straight").path
    n = 2001  # t step 0.02 s over 40 s
    cte = np.zeros(n)
    cte[500:600] = 0.6  # 100 samples = 2.0 s beyond 0.5 m
    cte[700:750] = -0.55
    ay = np.linspace(0.0, 4.0, n)
    m = metrics.compute(synthetic(n, cte=cte, lat_accel=ay), path)
    assert m["time_beyond_lane"] == pytest.approx(3.0, abs=1e-9)
    assert m["lat_accel_p95"] == pytest.approx(0.95 * 4.0, rel=1e-3)
    assert m["lat_jerk_p95"] == pytest.approx(4.0 / 40.0, rel=1e-6)


def test_localisation_metrics_need_the_column():
    path = build_course("straight").path
    n = 101
    tr = synthetic(n)
    tr.columns["loc_err"] = np.linspace(0.0, 1.0, n)
    m = metrics.compute(tr, path)
    assert m["final_loc_error"] == 1.0
    assert m["rms_loc_error"] == pytest.approx(math.sqrt(np.mean(np.linspace(0, 1, n) ** 2)))
    del tr.columns["loc_err"]
    assert math.isnan(metrics.compute(tr, path)["rms_loc_error"])


def test_recovery_metrics_of_a_damped_return():
    """cte = 0.5 e^{-at} cos(bt): its first extremum past the path is at
    t* = (π − atan(a/b)) / b (where d/dt = 0), and it enters the 0.1 m band for good after
    its last exit, found here on a grid 100x finer than the trace."""
    path = build_course("straight").path
    n = 4001
    t = np.linspace(0.0, 40.0, n)
    zeta, w = 0.5, 1.0
    wd = w * math.sqrt(1 - zeta**2)
    cte = 0.5 * np.exp(-zeta * w * t) * np.cos(wd * t)
    steer = 0.1 * np.sin(2.0 * t) * np.exp(-t)  # peak rate 0.2 rad/s at t = 0
    m = metrics.compute(synthetic(n, cte=cte, steer=steer), path)
    a, b = zeta * w, wd
    t_star = (math.pi - math.atan(a / b)) / b
    over = -0.5 * math.exp(-a * t_star) * math.cos(b * t_star)
    assert m["recovery_overshoot"] == pytest.approx(over, rel=1e-3)
    # the last exit from the band: where |cte| last exceeds 0.1 (found on a fine grid)
    fine = np.linspace(0, 40, 400001)
    c = 0.5 * np.exp(-zeta * w * fine) * np.cos(wd * fine)
    t_in = fine[np.flatnonzero(np.abs(c) > 0.1)[-1]]
    assert m["recovery_time"] == pytest.approx(t_in, abs=0.011)
    assert m["recovery_distance"] == pytest.approx(np.interp(t_in, t, synthetic(n)["dist"]),
                                                   abs=0.03)  # fmt: skip
    assert m["recovery_peak_steer_rate"] == pytest.approx(0.2, rel=0.02)  # a first difference
    # started on the path: a tracking run has no recovery metrics
    on_path = metrics.compute(synthetic(n, cte=0.05 * np.sin(t)), path)
    assert all(math.isnan(on_path[k]) for k in metrics.names_in("recovery"))
    # a heading error alone is a recovery too; this one never leaves the band (its peak is
    # 0.3 sin(π/4) e^{-π/4} = 0.097 m), so it is back at once and the window (2 s) ends
    # before it crosses the path at t = π
    he = np.where(t < 1.0, 0.1, 0.0)
    m2 = metrics.compute(synthetic(n, cte=0.3 * np.sin(t) * np.exp(-t), heading_err=he), path)
    assert m2["recovery_time"] == 0.0 and m2["recovery_overshoot"] == 0.0


def test_a_band_entry_too_late_to_stay_2_s_is_no_recovery():
    """Regression (issue 29's review): a run that enters the band less than the 2 s hold
    before its end used to count as recovered there; EKF runs that never settled got a
    recovery distance of nearly the course's length, which decided verdicts."""
    path = build_course("straight").path
    n = 2001  # 40 s at 0.02 s
    t = np.linspace(0.0, 40.0, n)
    late = np.where(t < 39.0, 0.5, 0.05)  # in the band for the last second only
    m = metrics.compute(synthetic(n, cte=late), path)
    assert math.isnan(m["recovery_time"]) and math.isnan(m["recovery_distance"])
    held = np.where(t < 38.0, 0.5, 0.05)  # the last 2 s: a recovery at 38 s
    assert metrics.compute(synthetic(n, cte=held), path)["recovery_time"] == pytest.approx(
        38.0, abs=0.021
    )


def test_recovery_that_never_settles_is_nan_and_scenarios_are_columns():
    from pathbench.campaign.schema import loads_campaign

    path = build_course("straight").path
    t = np.linspace(0.0, 40.0, 2001)
    m = metrics.compute(synthetic(2001, cte=0.5 * np.cos(t)), path)  # never settles
    assert math.isnan(m["recovery_time"]) and m["recovery_overshoot"] == pytest.approx(0.5, 1e-3)
    camp = loads_campaign("""
courses: [straight]
speeds_kmh: [20]
trackers: {stanley: {}}
sim: {initial_offset: [0, 0.5], initial_heading_deg: [0, 5]}
""")
    got = [(j.axes["sim.initial_offset"], j.axes["sim.initial_heading_deg"], j.axes["scenario"])
           for j in camp.jobs]  # fmt: skip
    assert got == [(0, 0, "tracking"), (0, 5, "recovery"), (0.5, 0, "recovery"),
                   (0.5, 5, "recovery")]  # fmt: skip
    # the scenario is a column, not part of the job: ids are those of the same job alone
    one = loads_campaign("courses: [straight]\nspeeds_kmh: [20]\ntrackers: {stanley: {}}\n"
                         "sim: {initial_offset: 0.5}\n")  # fmt: skip
    assert one.jobs[0].job_id == camp.jobs[2].job_id


def test_controller_time_keeps_the_warm_up_call_apart():
    """The first tracker call (the warm-up: a first Riccati solution, a first solve) is the
    run's outlier: it has its own metric, and the mean and p99 describe the calls after it
    (before, one 20 ms first call among 0.02–0.05 ms calls put the mean above the p99)."""
    path = build_course("straight").path
    n = 1001
    ms = np.full(n, 0.02)
    ms[1::10] = 0.05  # every tenth call is slower: the p99 of the steady calls is 0.05
    ms[0] = 20.0
    m = metrics.compute(synthetic(n, ctrl_ms=ms), path)
    assert m["ctrl_ms_first"] == 20.0
    assert m["ctrl_ms_mean"] == pytest.approx(0.023, rel=1e-12)  # 900 × 0.02 + 100 × 0.05
    assert m["ctrl_ms_p99"] == pytest.approx(0.05, rel=1e-12)
    assert m["ctrl_ms_mean"] < m["ctrl_ms_p99"] < m["ctrl_ms_first"]
    one = metrics.compute(synthetic(1, ctrl_ms=[3.0]), path)  # only the warm-up call
    assert one["ctrl_ms_first"] == 3.0 and math.isnan(one["ctrl_ms_mean"])
    assert "after the first" in metrics.METRICS.get("ctrl_ms_mean").description
