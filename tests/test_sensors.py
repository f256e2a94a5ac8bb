"""Sensors and the EKF: consistency (NEES), loop-closure drift, GNSS bounding, sideslip."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from scipy.stats import chi2, norm

from pathbench.control.estimation import Ekf, SensorSpec, SensorSuite
from pathbench.control.speed.pid import PIDSpeed
from pathbench.control.trackers.stanley import Stanley
from pathbench.model.courses import build_course, load_course
from pathbench.model.vehicle.models import BicycleModel
from pathbench.model.vehicle_files import load_vehicle
from pathbench.sim.loop import SimSettings, closed_loop

VEH = load_vehicle("e2o")


def _run(course: Any, kmh: float, sensors: SensorSpec | None = None, seed: int = 0, **sim):
    tr = Stanley(Stanley.Params(), VEH, 1.0 / sim.get("control_hz", 50.0))
    sp = PIDSpeed(PIDSpeed.Params(), VEH)
    c = load_course(course) if isinstance(course, str) else course
    return closed_loop(c, VEH, tr, sp, kmh / 3.6, SimSettings(**sim), sensors=sensors, seed=seed)


def _nees_over_seeds(course: str, gnss_hz: float, m: int = 20) -> tuple[float, float, float]:
    """Average NEES over ``m`` seeds and over time (after a 2 s entry transient).

    The true car is driven on the true state at 100 Hz (one trace sample per IMU
    sample); the filter runs on sensor samples of that trajectory. The gyro bias and
    encoder scale error of each seed are drawn from the filter's own priors (as
    stratified normal quantiles, so 20 seeds cover the prior evenly).
    """
    tr = _run(course, 20.0, control_hz=100.0).trace
    q = norm.ppf((np.arange(m) + 0.5) / m)
    biases = np.random.default_rng(1).permutation(q) * SensorSpec().ekf_gyro_bias_std
    scales = np.random.default_rng(2).permutation(q) * SensorSpec().ekf_scale_std
    cols = [tr[c] for c in ("x", "y", "yaw", "v", "yaw_rate", "vx", "lat_accel")]
    x, y, yaw, v, r, vx, ay = cols
    total = np.zeros(len(x))
    for seed in range(m):
        spec = SensorSpec(
            gnss_hz=gnss_hz, gyro_bias=float(biases[seed]), encoder_scale_error=float(scales[seed])
        )
        suite = SensorSuite(spec, VEH, 0.01, seed, (x[0], y[0], yaw[0], v[0], r[0]))
        for k in range(len(x)):
            suite.step(k, x[k], y[k], vx[k], r[k], ay[k])
            total[k] += suite.ekf.nees((x[k], y[k], yaw[k], v[k], r[k]))
    anees = float(np.mean(total[200:] / m))
    n = 5
    return anees, chi2.ppf(0.025, n * m) / m, chi2.ppf(0.975, n * m) / m


@pytest.mark.parametrize("course", ["straight", "circle"])
@pytest.mark.parametrize("gnss_hz", [0.0, 1.0])
def test_ekf_nees_within_chi_square_bounds(course: str, gnss_hz: float) -> None:
    """Bar-Shalom's consistency test: the seed-averaged NEES of the 5 states x, y, yaw,
    v, r lies in the two-sided 95 % chi-square interval of 5 m degrees of freedom
    (averaging over time as well only narrows its spread)."""
    anees, lo, hi = _nees_over_seeds(course, gnss_hz)
    print(f"{course} gnss {gnss_hz:g} Hz: ANEES {anees:.2f}, 95 % bounds [{lo:.2f}, {hi:.2f}]")
    assert lo <= anees <= hi


def test_loop_closure_drift() -> None:
    """The paper's check: a 235 m closed loop on encoder + IMU (no GNSS); the end point
    of the estimate misses the true end point by the dead-reckoning drift."""
    drifts = []
    for seed in range(5):
        res = _run("loop", 20.0, SensorSpec(), seed=seed)
        assert res.status == "ok"
        drifts.append(float(res.trace["loc_err"][-1]))
        dist = float(res.trace["dist"][-1])
    mean = float(np.mean(drifts))
    print(
        f"loop closure over {dist:.0f} m at 20 km/h, 5 seeds: end-point drift "
        f"{', '.join(f'{d:.2f}' for d in drifts)} m, mean {mean:.2f} m "
        f"({100 * mean / dist:.2f} % of distance; paper: 1.2 m over 235 m)"
    )
    assert 230.0 < dist < 240.0
    # plausible for a 3e-4 rad/s gyro bias and 0.5 % encoder scale error over 42 s
    assert 0.05 < mean < 3.0
    assert max(drifts) < 3.0


def test_gnss_keeps_the_error_bounded() -> None:
    """Three laps (705 m): without GNSS the drift grows lap by lap; with 1 Hz GNSS
    (0.5 m noise) the error stays below 1 m all the way."""
    loop3 = build_course("stadium", {"laps": 3})
    dr = _run(loop3, 20.0, SensorSpec(gyro_bias=1e-3), seed=1)
    gn = _run(loop3, 20.0, SensorSpec(gyro_bias=1e-3, gnss_hz=1.0), seed=1)
    assert dr.status == gn.status == "ok"
    e_dr, e_gn = dr.trace["loc_err"], gn.trace["loc_err"]
    print(f"dead reckoning: end {e_dr[-1]:.2f} m; GNSS: max {e_gn.max():.2f} m, end {e_gn[-1]:.2f}")
    assert e_gn.max() < 1.0
    assert e_dr[-1] > 2.0 * e_gn[-1]


def test_exact_sensors_track_the_truth_on_a_straight() -> None:
    """Noise-free, bias-free sensors: the estimate stays on the true state (the motion
    model is exact on a straight at constant speed)."""
    spec = SensorSpec(
        encoder_std=0.0, encoder_scale_error=0.0, gyro_std=0.0, gyro_bias=0.0, accel_std=0.0,
        accel_bias=0.0,
    )  # fmt: skip
    res = _run("straight", 20.0, spec)
    assert res.status == "ok"
    assert float(np.max(res.trace["loc_err"])) < 0.01
    assert float(np.max(np.abs(res.trace["loc_yaw_err"]))) < 1e-3


def test_truth_estimator_sees_the_true_state() -> None:
    res = _run("lane_change", 20.0)
    assert float(np.max(res.trace["loc_err"])) == 0.0


@pytest.mark.parametrize("kmh", [20.0, 50.0])
def test_sideslip_model_matches_steady_state_cornering(kmh: float) -> None:
    """The EKF's β = κ (lr − m lf v²/(cr L)) (Rajamani ch. 3, steady-state cornering)
    against the dynamic model with linear tyres in steady cornering."""
    veh = VEH.replace(tire="linear")
    m = BicycleModel(veh, hold_speed=True)
    v = kmh / 3.6
    st = (0.0, 0.0, 0.0, v, 0.0, 0.0)
    for _ in range(2000):
        st = m.step(*st, 0.02, 0.0, 0.0, 0.01)
    _, _, _, vx, vy, r = st
    beta_sim = math.atan2(vy, vx)
    ekf = Ekf(SensorSpec(), veh, (0, 0, 0, v, r))
    beta_model = ekf.sideslip(math.hypot(vx, vy), r)[0]
    assert beta_model == pytest.approx(beta_sim, rel=0.02, abs=2e-4)


def test_sensor_rates_must_divide_the_step() -> None:
    from pathbench.core.config import ParamError

    with pytest.raises(ParamError, match="imu_hz"):
        SensorSpec(imu_hz=30.0).periods(0.01)
    assert SensorSpec(gnss_hz=0.0).periods(0.01) == (2, 1, 0)


def test_gnss_bias_pulls_the_estimate_by_the_bias() -> None:
    """A GNSS that reads 0.5 m north of the truth: the fused estimate ends near 0.5 m off
    (GNSS is the only absolute position reference)."""
    res = _run("loop", 20.0, SensorSpec(gnss_hz=1.0, gnss_bias_y=0.5), seed=1)
    tail = res.trace["loc_err"][-500:]
    assert float(np.mean(tail)) == pytest.approx(0.5, abs=0.15)


def test_fusing_the_accelerometer_hurts() -> None:
    """Why ekf_use_lat_accel is off by default. Fused as a_y = v r, the accelerometer makes
    the gyro bias and the speed ratio observable through a model that is wrong whenever
    v̇y ≠ 0 (entering and leaving the turns); those constant states take that error for
    good and heading and distance drift, even with perfect sensors."""
    perfect = dict(encoder_std=0.0, encoder_scale_error=0.0, gyro_std=0.0, gyro_bias=0.0,
                   accel_std=0.0, accel_bias=0.0)  # fmt: skip
    off = _run("loop", 20.0, SensorSpec(**perfect), seed=1).trace["loc_err"][-1]
    on = _run("loop", 20.0, SensorSpec(ekf_use_lat_accel=True, **perfect), seed=1)
    real_off = _run("loop", 20.0, SensorSpec(), seed=1).trace["loc_err"][-1]
    real_on = _run("loop", 20.0, SensorSpec(ekf_use_lat_accel=True), seed=1).trace["loc_err"][-1]
    print(f"end-point error, perfect sensors: accelerometer off {off:.3f} m, fused "
          f"{on.trace['loc_err'][-1]:.2f} m; default sensors: {real_off:.2f} m, fused "
          f"{real_on:.2f} m")  # fmt: skip
    assert off < 0.02
    assert on.trace["loc_err"][-1] > 0.5
    assert real_on > 3.0 * real_off


@pytest.mark.parametrize("spec", [SensorSpec(), SensorSpec(gnss_hz=1.0),
                                  SensorSpec(gnss_hz=5.0, ekf_use_lat_accel=True)])  # fmt: skip
def test_fused_step_equals_the_reference_filter(spec: SensorSpec) -> None:
    """The fused (compiled or interpreted CasADi) step gives the NumPy reference's estimate
    and covariance at every step of a run, to 1e-9."""
    tr = _run("circle", 20.0, control_hz=100.0).trace
    x, y, yaw, v, r, vx, ay = (tr[c] for c in ("x", "y", "yaw", "v", "yaw_rate", "vx",
                                               "lat_accel"))  # fmt: skip
    fast = SensorSuite(spec, VEH, 0.01, 3, (x[0], y[0], yaw[0], v[0], r[0]))
    ref = SensorSuite(spec, VEH, 0.01, 3, (x[0], y[0], yaw[0], v[0], r[0]), fast=False)
    assert fast._fast and not ref._fast
    worst = 0.0
    for k in range(len(x)):
        for s in (fast, ref):
            s.step(k, x[k], y[k], vx[k], r[k], ay[k])
        worst = max(worst, float(np.abs(fast.ekf.x - ref.ekf.x).max()),
                    float(np.abs(fast.ekf.P - ref.ekf.P).max()))  # fmt: skip
        if k % 50 == 0:
            assert fast.estimate() == pytest.approx(ref.estimate(), abs=1e-9)
    assert worst < 1e-9
