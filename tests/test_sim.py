"""The closed loop: statuses, sampling, saturation, starts, determinism."""

from __future__ import annotations

import math

import numpy as np
import pytest

import pathbench as pb
from pathbench.control.speed import SPEED_CONTROLLERS
from pathbench.control.trackers.base import Tracker
from pathbench.core.config import ParamError, build
from pathbench.core.errors import ConfigError
from pathbench.sim.trace import COLUMNS
from tests.conftest import run


class Constant(Tracker):
    """Always the same steering command (a test double of the tracker protocol)."""

    class Params:  # accepts anything
        def __init__(self, **kw):
            self.value = kw.get("value", 0.0)

    def __init__(self, value, vehicle):
        self.params = self.Params(value=value)
        self.vehicle = vehicle

    def reset(self):
        pass

    def steer(self, obs, path):
        return self.params.value


def _sim(veh, tracker, course="straight", kmh=20.0, **cfg):
    spd = SPEED_CONTROLLERS.get("pid")({}, veh)
    course_ = pb.load_course(course)
    return pb.closed_loop(course_, veh, tracker, spd, kmh / 3.6, pb.SimSettings(**cfg))


def test_ok_run_trace_layout(e2o):
    res = run("sinusoid", e2o, "stanley", 20.0)
    assert res.status == "ok" and res.reason == "end of course reached"
    tr = res.trace
    assert list(COLUMNS) == list(tr.columns)
    assert np.allclose(np.diff(tr["t"]), 0.02)
    assert tr["s"][-1] > load_len("sinusoid") - 0.2
    assert res.metrics["completion"] == 1.0
    assert tr["dist"][-1] == pytest.approx(tr["s"][-1], rel=0.02)
    assert res.steps == pytest.approx(tr["t"][-1] / 0.01, abs=2)


def load_len(name):
    return pb.load_course(name).length


def test_diverged_and_saturated(e2o):
    res = _sim(e2o, Constant(5.0, e2o))
    assert res.status == "diverged" and "cross-track error" in res.reason
    assert np.max(res.trace["steer_cmd"]) == pytest.approx(e2o.max_steer)
    assert np.max(res.trace["steer"]) <= e2o.max_steer + 1e-12
    assert res.metrics["completion"] < 0.5
    nan = _sim(e2o, Constant(math.nan, e2o))
    assert nan.status == "diverged" and "non-finite" in nan.reason


def test_timeout(e2o):
    res = _sim(e2o, Constant(0.0, e2o), max_time_s=2.0)
    assert res.status == "timeout"
    assert res.trace["t"][-1] == pytest.approx(2.0, abs=0.02)


def test_rolling_and_standing_start(e2o):
    rolling = run("straight", e2o, "stanley", 35.0)
    assert rolling.trace["v"][0] == pytest.approx(35 / 3.6)
    assert rolling.metrics["rms_speed_error"] < 0.02  # bumpless: holds its speed
    standing = run("straight", e2o, "stanley", 20.0, start="standing")
    assert standing.status == "ok"
    assert standing.trace["v"][0] == 0.0
    assert standing.trace["v"][-1] == pytest.approx(20 / 3.6, rel=0.02)


def test_deterministic(e2o):
    a = run("lane_change", e2o, "pure_pursuit", 35.0)
    b = run("lane_change", e2o, "pure_pursuit", 35.0)
    for k in a.trace.columns:
        if k != "ctrl_ms":
            assert np.array_equal(a.trace[k], b.trace[k]), k


def test_settings_validation():
    with pytest.raises(ParamError, match="whole multiple"):
        pb.SimSettings(dt=0.01, control_hz=30.0)
    with pytest.raises(ConfigError, match=r"sim.model: expected one of dynamic, kinematic"):
        build(pb.SimSettings, {"model": "dynamc"}, prefix="sim")
    assert pb.SimSettings(dt=0.005, control_hz=100).steps_per_control == 2


def test_speed_pid_anti_windup(e2o):
    from pathbench.control.observation import Observation

    pid = SPEED_CONTROLLERS.get("pid")({"kp": 1.0, "ki": 1.0}, e2o)
    pid.reset(0.0)
    obs = Observation(vx=0.0)
    for _ in range(500):  # 10 s saturated at full throttle
        assert pid.command(20.0, obs, 0.02) == 1.0
    obs.vx = 20.0  # reached: without anti-windup the integral would hold the throttle at 1
    assert pid.command(20.0, obs, 0.02) < 0.5


def test_trace_steer_is_the_angle_applied_over_the_row(e2o):
    """With ideal steering the applied angle is the command of the same row (no delay);
    with the actuator, a constant command appears after the transport delay, first as
    the start of the ramp (the row's angle is where the step begins)."""
    res = run("lane_change", e2o, "stanley", 20.0, ideal_steer=True)
    tr = res.trace
    assert np.array_equal(tr["steer"], tr["steer_cmd"])
    cfg = pb.SimSettings(duration_s=1.0)
    trk = Constant(0.05, e2o)
    spd = SPEED_CONTROLLERS.get("pid")({}, e2o)
    tr = pb.closed_loop(pb.load_course("straight"), e2o, trk, spd, 5.0, cfg).trace
    # 0.04 s delay = 2 control periods of 0.02 s: rows 0-2 start at 0, row 3 is under way
    assert tr["steer"][:3].tolist() == [0.0, 0.0, 0.0] and tr["steer"][3] > 0.0
