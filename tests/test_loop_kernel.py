"""The compiled closed loop gives the Python loop's trace bit for bit: every built-in law
tracker on every shipped course, from an offset and from rest, with ideal steering, on the
kinematic model, to a duration, into a divergence; and the loops it does not cover run in
Python."""

from __future__ import annotations

import math

import numpy as np
import pytest

import pathbench as pb
from pathbench.control.speed import SPEED_CONTROLLERS
from pathbench.control.trackers import TRACKERS
from pathbench.core import jit
from pathbench.sim import loop_kernel
from pathbench.sim.loop import closed_loop

pytestmark = pytest.mark.skipif(not jit.enabled(), reason="numba is off or not installed")

LAWS = ["stanley", "pure_pursuit", "pid", "rear_wheel_feedback", "lqr"]
COURSES = ["straight", "lane_change", "circle", "sinusoid", "figure_eight", "u_turn", "loop",
           "stadium", "road_3km", "circuit"]  # fmt: skip


CALLS: list[int] = []  # the runs the compiled loop made, so a test sees which loop ran


@pytest.fixture(autouse=True)
def _count(monkeypatch):
    real = loop_kernel.run_loop

    def counted(*args, **kwargs):
        CALLS.append(1)
        return real(*args, **kwargs)

    CALLS.clear()
    monkeypatch.setattr(loop_kernel, "run_loop", counted)


def _both(course, tracker, kmh, *, params=None, vehicle="e2o", plant=None, **settings):
    veh = pb.load_vehicle(vehicle)
    path = pb.load_course(course)
    out = []
    for loop in ("auto", "python"):
        trk = TRACKERS.get(tracker)(params or {}, veh)
        spd = SPEED_CONTROLLERS.get("pid")({}, veh)
        before = len(CALLS)
        out.append(closed_loop(path, veh, trk, spd, kmh / 3.6, pb.SimSettings(**settings),
                               plant=plant, loop=loop))  # fmt: skip
        assert len(CALLS) == before + (loop == "auto")  # the compiled loop ran, then Python
    return out


def _same(fast, slow):
    assert (fast.status, fast.reason, fast.steps) == (slow.status, slow.reason, slow.steps)
    assert set(fast.trace.columns) == set(slow.trace.columns)
    for name, col in slow.trace.columns.items():
        if name != "ctrl_ms":  # a wall time
            assert np.array_equal(fast.trace[name], col, equal_nan=True), name
    timed = {k for k in slow.metrics if k.startswith("ctrl_ms")}
    for k, v in slow.metrics.items():
        if k not in timed:
            assert fast.metrics[k] == v or (v != v and fast.metrics[k] != fast.metrics[k]), k


@pytest.mark.parametrize("course", COURSES)
@pytest.mark.parametrize("tracker", LAWS)
def test_compiled_loop_is_the_python_loop_bit_for_bit(course, tracker):
    fast, slow = _both(course, tracker, 35.0, initial_offset=0.5)
    _same(fast, slow)
    assert len(fast.trace) > 50
    assert fast.metrics["ctrl_ms_mean"] > 0  # the compiled loop times the law


@pytest.mark.parametrize(
    "settings",
    [{"start": "standing"}, {"ideal_steer": True}, {"model": "kinematic"},
     {"duration_s": 3.0}, {"initial_heading": 0.4, "initial_offset": -1.0},
     {"control_hz": 100.0}, {"control_hz": 20.0}, {"max_time_s": 4.0}],
)  # fmt: skip
@pytest.mark.parametrize("tracker", LAWS)
def test_every_setting_the_compiled_loop_covers(tracker, settings):
    _same(*_both("lane_change", tracker, 20.0, **settings))


def test_a_perturbed_plant_a_long_straight_and_lqr_beyond_its_first_table():
    """A plant other than the nominal car (the studies' variants), the 2 km straight, and LQR
    at 80 km/h, where the gain table grows past its first 64 bands (16 m/s)."""
    plant = pb.load_vehicle("e2o").replace(mass=1100.0, cf=0.9 * pb.load_vehicle("e2o").cf)
    _same(*_both("sinusoid", "stanley", 35.0, plant=plant, initial_offset=0.5))
    _same(*_both("long_straight", "pure_pursuit", 35.0, initial_offset=0.5))
    fast, slow = _both("straight", "lqr", 80.0, initial_offset=0.5)
    _same(fast, slow)
    assert fast.trace["vx"].max() > 16.0


def test_the_timeout_and_a_non_finite_law_end_the_same_way():
    from pathbench.control.trackers.base import LawTracker
    from pathbench.control.trackers.stanley import Stanley

    fast, slow = _both("straight", "stanley", 10.0, max_time_s=2.0)
    assert fast.status == "timeout"
    _same(fast, slow)

    def nan_law(tp, ts, pk, ob):  # NaN from t = 1 s (ob[3] is the speed; tp[0] a switch)
        ts[0] = ts[0] + tp[0]
        return math.nan if ts[0] > 50.0 else 0.0

    class Broken(LawTracker):  # a plugin's law tracker: compiled like the built-in ones
        law = staticmethod(nan_law)
        Params = Stanley.Params

        def law_params(self):
            return np.array([1.0])

    veh = pb.load_vehicle("e2o")
    out = []
    for loop in ("auto", "python"):
        out.append(closed_loop(pb.load_course("straight"), veh, Broken({}, veh),
                               SPEED_CONTROLLERS.get("pid")({}, veh), 5.0, loop=loop))  # fmt: skip
    _same(*out)
    assert out[0].status == "diverged" and "non-finite steering" in out[0].reason


def test_a_divergence_and_the_lqr_gain_requests_are_the_same():
    """PID with a far too high gain diverges; LQR from rest designs ~40 speed bands, each
    asked for by the compiled law and served in Python."""
    fast, slow = _both("sinusoid", "pid", 35.0, params={"kp": 1.0, "kd": 0.0})
    assert fast.status == "diverged"
    _same(fast, slow)
    fast, slow = _both("sinusoid", "lqr", 35.0, start="standing")
    _same(fast, slow)


def test_a_curvature_profile_by_distance_is_the_same():
    """The long drive's speed: the curvature-limited profile's table, read by the compiled
    loop with the profile's own function."""
    from pathbench.control.speed.profiles import make_profile

    veh = pb.load_vehicle("e2o")
    course = pb.load_course("road_3km")
    prof = make_profile("curvature", {}, 50 / 3.6, course.path)
    out = []
    for loop in ("auto", "python"):
        trk = TRACKERS.get("stanley")({}, veh)
        spd = SPEED_CONTROLLERS.get("pid")({}, veh)
        assert loop_kernel.supported(trk, spd, prof, plain=True)
        out.append(closed_loop(course, veh, trk, spd, prof, loop=loop))
    _same(*out)
    assert out[0].status == "ok" and out[0].trace["v_ref"].min() < 0.8 * 50 / 3.6


def test_runs_it_does_not_cover_run_in_python():
    veh = pb.load_vehicle("e2o")
    stanley = TRACKERS.get("stanley")({}, veh)
    pid = SPEED_CONTROLLERS.get("pid")({}, veh)
    assert loop_kernel.supported(stanley, pid, 5.0, plain=True)
    assert not loop_kernel.supported(stanley, pid, 5.0, plain=False)  # noise, EKF, road
    assert not loop_kernel.supported(stanley, pid, lambda t: 5.0, plain=True)  # a profile
    adaptive = SPEED_CONTROLLERS.get("adaptive_pid")({}, veh)
    assert not loop_kernel.supported(stanley, adaptive, 5.0, plain=True)
    assert not loop_kernel.supported(TRACKERS.get("mpc")({}, veh), pid, 5.0, plain=True)

    class Mine(type(stanley)):  # a plugin that changes the law: the Python loop runs it
        def steer(self, obs, path):
            return 0.5 * super().steer(obs, path)

    assert not loop_kernel.supported(Mine({}, veh), pid, 5.0, plain=True)
