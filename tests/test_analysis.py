"""The linear closed-loop analysis against closed forms, an independent design, and the
nonlinear simulator."""

from __future__ import annotations

import dataclasses
import math
import subprocess
import sys

import numpy as np
import pyarrow.parquet as pq
import pytest

import pathbench as pb
from pathbench.analysis.linear import analyze_point, margins, plant
from pathbench.analysis.stability import agreement, analyze, check, simulate_converges
from pathbench.core.errors import ConfigError

VEH = pb.load_vehicle("e2o")


def _continuous(poles: np.ndarray, T: float) -> np.ndarray:
    z = poles[np.abs(poles) > 1e-6]
    return np.log(z.astype(complex)) / T


def test_pure_pursuit_about_a_straight_is_second_order_with_the_closed_form():
    """Kinematic model, ideal steering, (nearly) continuous time: from the rear axle,
    ë = v² δ / L with δ ≈ 2L (−e/L_d − e_ψ)/L_d, so ë + (2v/L_d) ė + (2v²/L_d²) e = 0:
    ω = √2 v / L_d and ζ = 1/√2, whatever v and L_d."""
    for kmh, k, d in ((20, 0.3, 2.0), (35, 0.1, 4.0)):
        v = kmh / 3.6
        r = analyze_point("pure_pursuit", {"k": k, "d": d}, VEH, v, model="kinematic",
                          ideal=True, control_period=0.001)  # fmt: skip
        ld = k * v + d
        assert r["zeta"] == pytest.approx(1 / math.sqrt(2), rel=2e-3)
        assert r["wn"] == pytest.approx(math.sqrt(2) * v / ld, rel=5e-3)
        assert r["fit_residual"] < 1e-4


def test_stanley_on_the_kinematic_model_decays_at_k_v_over_v_plus_k_soft():
    """Front-axle error e_f = e1 + lf e2: ė_f = v e2 + v δ, and δ ≈ −e2 − k e_f/(v + k_s), so
    ė_f = −k v/(v + k_s) e_f; the heading error decays at v/L."""
    v = 20 / 3.6
    for k, ks in ((2.5, 1.0), (1.0, 3.0)):
        r = analyze_point("stanley", {"k": k, "k_soft": ks}, VEH, v, model="kinematic",
                          ideal=True, control_period=0.001)  # fmt: skip
        s = np.sort(_continuous(r["poles"], 0.001).real)[-2:]
        expect = np.sort([-k * v / (v + ks), -v / VEH.wheelbase])
        assert s == pytest.approx(expect, rel=0.015)


def test_lqr_closed_loop_poles_equal_its_own_design():
    """The identified LQR law closes the loop with the poles of Φ − Γ K from its own Riccati
    design (ideal steering, the design's model and period) to 1e-9."""
    from pathbench.control.trackers.lqr import LQR, discrete_gain

    v, T = 5.0, 0.02  # a band centre of the gain schedule: the gain is designed at v
    p = LQR.Params()
    q = np.diag([p.q1, p.q2, p.q3, p.q4])
    K, ad, bd = discrete_gain(VEH, v, T, q, p.r)
    want = np.sort_complex(np.linalg.eigvals(ad - bd @ K))
    r = analyze_point("lqr", {}, VEH, v, ideal=True, control_period=T)
    got = np.sort_complex(r["poles"][np.abs(r["poles"]) > 1e-6])
    assert len(got) == 4 and np.max(np.abs(got - want)) < 1e-9


def test_margins_of_a_known_discrete_loop():
    """A pure integrator loop L(z) = g T / (z − 1) (ZOH of g/s): the gain crossover where
    |L| = 1, the phase there, and the −180° crossing at Nyquist give closed forms."""
    from pathbench.analysis.linear import Law, Loop

    T, g = 0.02, 5.0
    # plant x+ = x + T u, measured x; law u = -g x  → L = g T / (z − 1)
    loop = Loop(np.array([[1 - g * T]]), np.zeros(1), T,
                (np.array([[1.0]]), np.array([[T]]), np.array([[1.0]])),
                (np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), np.array([[-g]])),
                Law(0.0, [np.array([-g])], [], 0.0))  # fmt: skip
    m = margins(loop)
    # |gT/(e^{jωT} − 1)| = 1  ⇔  2 sin(ωT/2) = gT
    wc = 2 / T * math.asin(g * T / 2)
    phase = -90 - math.degrees(wc * T / 2)  # arg 1/(e^{jθ} − 1) = −π/2 − θ/2
    assert m["crossover"] == pytest.approx(wc, rel=1e-6)
    assert m["phase_margin_deg"] == pytest.approx(180 + phase, abs=1e-4)
    assert m["delay_margin"] == pytest.approx(math.radians(180 + phase) / wc, rel=1e-6)
    assert m["gain_margin"] == pytest.approx(2 / (g * T), rel=1e-9)  # |L| = gT/2 at Nyquist


@pytest.mark.parametrize("tracker", ["pure_pursuit", "stanley", "mpc"])
def test_steady_state_arc_error_matches_the_simulator_at_10_kmh(tracker):
    """On the 20 m circle at 10 km/h the linear prediction of the steady-state cte is
    within 5 % of the simulated one (dynamic bicycle, Fiala tyres, full actuator)."""
    from pathbench.model.courses import build_course
    from pathbench.sim.loop import simulate
    from pathbench.sim.runspec import RunSpec

    pred = analyze_point(tracker, {}, VEH, 10 / 3.6, kappa=1 / 20)["ss_cte"]
    res = simulate(RunSpec.create(course=build_course("circle", {"radius": 20.0}),
                                  speed_kmh=10, tracker=tracker, vehicle=VEH))  # fmt: skip
    sim = res.metrics["ss_cte"]
    assert abs(sim) > 5e-3 and pred == pytest.approx(sim, rel=0.05)


def _bisect(f, lo: float, hi: float, tol: float = 0.002) -> float:
    while hi - lo > tol:
        mid = (lo + hi) / 2
        lo, hi = (lo, mid) if f(mid) else (mid, hi)
    return (lo + hi) / 2


@pytest.mark.parametrize(("tracker", "kmh"),
                         [("stanley", 20), ("stanley", 35), ("pure_pursuit", 20),
                          ("pure_pursuit", 35)])  # fmt: skip
def test_delay_margin_agrees_with_the_simulated_diverging_delay(tracker, kmh):
    """The predicted delay margin and the smallest extra steering delay at which the
    nonlinear loop (straight, 0.1 m offset) no longer converges agree within 20 %."""
    dm = analyze_point(tracker, {}, VEH, kmh / 3.6)["delay_margin"]
    sim = _bisect(lambda e: not simulate_converges(tracker, {}, VEH, kmh, e)[0], 0.0, 0.4)
    print(f"{tracker} {kmh} km/h: delay margin {dm:.4f} s, simulated {sim:.4f} s")
    assert dm == pytest.approx(sim, rel=0.2)


@pytest.mark.slow
@pytest.mark.parametrize("tracker", ["pure_pursuit", "stanley", "pid", "lqr", "mpc"])
def test_stability_maps_agree_with_the_simulator(tracker):
    """Speed × extra steering delay: at least 95 % of the simulated points away from the
    predicted boundary (one grid step) fall on the predicted side."""
    an = analyze(tracker, vehicle=VEH, speeds_kmh=[10, 20, 30, 40, 50],
                 sweep=("extra_steer_delay", [0.0, 0.05, 0.1, 0.15, 0.2]))  # fmt: skip
    an = check(an)
    ok, n = agreement(an)
    print(f"{tracker}: {ok} of {n} points agree")
    assert n >= 8 and ok / n >= 0.95


def test_the_kinematic_plant_and_bad_input():
    p = plant(VEH, 5.0, "kinematic", ideal=True)
    assert p.names == ("e1", "e2") and p.B[0, 0] == pytest.approx(5.0 * VEH.lr / VEH.wheelbase)
    with pytest.raises(ConfigError, match="speed must be > 0"):
        plant(VEH, 0.0)
    with pytest.raises(ConfigError, match="unknown model 'kinetic'"):
        plant(VEH, 5.0, "kinetic")
    with pytest.raises(ConfigError, match=r"stanley has no parameter 'kk'.*did you mean"):
        analyze("stanley", vehicle=VEH, speeds_kmh=[10], sweep=("kk", [1.0]))


def test_a_tracker_whose_linearisation_is_not_finite_is_refused():
    from pathbench.control.trackers import TRACKERS
    from pathbench.control.trackers.stanley import Stanley

    snap = TRACKERS.snapshot()
    try:

        @TRACKERS.register("nan_tracker")
        class NaNTracker(Stanley):
            def steer(self, obs, path):
                return math.nan

        with pytest.raises(ConfigError, match="not finite"):
            analyze_point("nan_tracker", {}, VEH, 5.0)
    finally:
        TRACKERS.restore(snap)


def test_analyze_cli_writes_the_map_with_units(tmp_path):
    out = tmp_path / "an"
    cmd = [sys.executable, "-m", "pathbench", "analyze", "stanley", "--speed-kmh", "10:50:5",
           "--sweep", "k=1:9:5", "--out", str(out)]  # fmt: skip
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert "stable range of k per speed" in proc.stdout and "delay margin" in proc.stdout
    assert "closed-loop poles (discrete" in proc.stdout
    tbl = pq.read_table(out / "analyze.parquet")
    assert tbl.num_rows == 25 and {"rho", "stable", "delay_margin", "k"} <= set(tbl.column_names)
    assert tbl.schema.field("delay_margin").metadata[b"unit"] == b"s"
    for png in ("stability_map.png", "loop_bode.png"):
        assert (out / png).read_bytes()[:4] == b"\x89PNG"
    for bad, needle in ((["--speed-kmh", "0"], "speeds must be > 0"),
                        (["--sweep", "kk=1:2:3"], "no parameter 'kk'")):  # fmt: skip
        p = subprocess.run([sys.executable, "-m", "pathbench", "analyze", "stanley", *bad,
                            "--out", str(out)], capture_output=True, text=True)  # fmt: skip
        assert p.returncode == 2 and needle in p.stderr and "Traceback" not in p.stderr


def test_extra_delay_enters_as_the_simulators_does():
    """The delay sweep adds to the vehicle's steering delay: the analysis at extra 0.05 s
    equals the analysis of a vehicle whose steer_delay is 0.05 s longer."""
    slower = dataclasses.replace(VEH, steer_delay=VEH.steer_delay + 0.05)
    a = analyze_point("stanley", {}, VEH, 8.0, extra_delay=0.05)
    b = analyze_point("stanley", {}, slower, 8.0)
    assert a["rho"] == pytest.approx(b["rho"], abs=1e-12)


def test_a_near_boundary_divergence_is_the_steering_rate_limit():
    """Stanley at 20 km/h with 0.1 s more steering delay: the linear loop is stable (barely),
    the run from 0.5 m off a straight diverges with the e2o's 0.5 rad/s rate limit and
    converges with the limit lifted; from 0.1 m it converges either way. The report's
    linear-analysis section names the rate limit for such disagreements."""
    from pathbench.model.courses import build_course
    from pathbench.sim.loop import simulate
    from pathbench.sim.runspec import RunSpec

    r = analyze_point("stanley", {}, VEH, 20 / 3.6, extra_delay=0.1)
    assert r["stable"] and r["delay_margin"] < 0.05

    def run(rate: float, offset: float) -> str:
        car = VEH.replace(steer_delay=VEH.steer_delay + 0.1, max_steer_rate=rate)
        spec = RunSpec.create(course=build_course("straight", {}), speed_kmh=20,
                              tracker="stanley", vehicle=VEH, plant=car,
                              sim={"initial_offset": offset})  # fmt: skip
        return simulate(spec).status

    assert run(VEH.max_steer_rate, 0.5) == "diverged"
    assert run(50.0, 0.5) == "ok" and run(VEH.max_steer_rate, 0.1) == "ok"
