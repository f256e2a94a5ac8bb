"""Rear-wheel feedback: Samson's law against its own linearisation and the kinematics of a
circle (numbers from the mathematics, not from a run)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from pathbench.control.observation import Observation
from pathbench.control.trackers import TRACKERS
from pathbench.core.errors import ConfigError
from pathbench.model.courses import load_course
from tests.conftest import run

RWF = "rear_wheel_feedback"


def rear_cte(res, course, veh):
    path = load_course(course).path
    tr = res.trace
    hint, out = 0.0, []
    for x, y, yaw in zip(tr["x"], tr["y"], tr["yaw"], strict=True):
        pr = path.project(x - veh.lr * math.cos(yaw), y - veh.lr * math.sin(yaw), hint)
        hint = pr.s
        out.append(pr.cte)
    return np.array(out)


def test_offset_decays_as_the_linearised_law_predicts(e2o):
    """Kinematic plant, ideal steering, 0.3 m off a straight at 10 km/h, critically damped
    gains (k_theta = 2 sqrt(k_e)): e(s) = e0 (1 + a s) exp(-a s), a = sqrt(k_e), so |e|
    falls to 10 % after a s = 3.890 (the root of (1 + x) e^-x = 0.1)."""
    k_e = 0.1
    gains = {"k_e": k_e, "k_theta": 2 * math.sqrt(k_e)}
    res = run("straight", e2o, RWF, 10.0, gains, model="kinematic", ideal_steer=True,
              initial_offset=0.3)  # fmt: skip
    assert res.status == "ok"
    e = rear_cte(res, "straight", e2o)
    dist = res.trace["dist"]
    assert e[0] == pytest.approx(0.3, abs=1e-3)
    x10 = brentq(lambda x: (1 + x) * math.exp(-x) - 0.1, 1.0, 10.0)
    assert x10 == pytest.approx(3.890, abs=1e-3)
    i = int(np.argmax(np.abs(e) < 0.03))
    assert dist[i] == pytest.approx(x10 / math.sqrt(k_e), rel=0.05)
    assert np.all(e > -1e-3)  # critically damped: no overshoot


def test_circle_steady_state_is_the_rear_axle_on_the_path(e2o):
    """Kinematic plant on the 20 m circle: the rear axle runs on the path, so the CG runs
    on the radius sqrt(R^2 + lr^2), i.e. a CG cross-track error of R - sqrt(R^2 + lr^2)."""
    res = run("circle", e2o, RWF, 10.0, model="kinematic")
    assert res.status == "ok"
    r = 20.0
    expected = r - math.sqrt(r * r + e2o.lr**2)  # outside the circle: negative (right)
    assert res.metrics["ss_cte"] == pytest.approx(expected, abs=2e-3)
    assert abs(rear_cte(res, "circle", e2o)[-100:]).max() < 2e-3


def test_law_by_hand(e2o):
    """One evaluation against the formula: on a straight, heading error 0.1 rad, rear axle
    0.2 m left, delta = atan(L (-k_theta th - k_e sin(th)/th e))."""
    trk = TRACKERS.get(RWF)({"k_e": 0.4, "k_theta": 1.5}, e2o, 0.02)
    trk.reset()
    path = load_course("straight").path
    th, e = 0.1, 0.2
    obs = Observation(x=10.0 + e2o.lr * math.cos(th), y=e + e2o.lr * math.sin(th), yaw=th,
                      vx=5.0)  # fmt: skip
    want = math.atan(e2o.wheelbase * (-1.5 * th - 0.4 * math.sin(th) / th * e))
    assert trk.steer(obs, path) == pytest.approx(want, abs=1e-9)


def test_bounds_are_declared_for_tuning():
    from pathbench.core.config import tunable

    bounds = {b.name: (b.low, b.high, b.scale) for b in tunable(TRACKERS.get(RWF).Params)}
    assert bounds == {"k_e": (0.01, 1.0, "log"), "k_theta": (0.063, 6.3, "log")}


def test_bad_gain(e2o):
    with pytest.raises(ConfigError, match=r"k_e: must be >= 0"):
        TRACKERS.get(RWF)({"k_e": -1}, e2o)
