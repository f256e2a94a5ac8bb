"""Pure pursuit and Stanley: convergence and the steady-state error understeer predicts."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pathbench.control.trackers import TRACKERS
from pathbench.core.config import ParamError
from pathbench.core.errors import ConfigError
from pathbench.model.courses import load_course
from tests.conftest import run

# reference point of each tracker, as an offset along the body axis from the CG
OFFSET = {"pure_pursuit": lambda v: -v.lr, "stanley": lambda v: v.lf}


def reference_cte(res, course, tracker, veh):
    """Cross-track error of the tracker's own reference point, per trace sample."""
    path = load_course(course).path
    off = OFFSET[tracker](veh)
    hint, out = 0.0, []
    tr = res.trace
    for x, y, yaw in zip(tr["x"], tr["y"], tr["yaw"], strict=True):
        pr = path.project(x + off * math.cos(yaw), y + off * math.sin(yaw), hint)
        hint = pr.s
        out.append(pr.cte)
    return np.array(out)


@pytest.mark.parametrize("tracker", ["pure_pursuit", "stanley"])
@pytest.mark.parametrize("course", ["circle", "straight"])
def test_kinematic_convergence_from_offset(e2o, tracker, course):
    res = run(course, e2o, tracker, 10.0, model="kinematic", initial_offset=1.0)
    assert res.status == "ok"
    e = reference_cte(res, course, tracker, e2o)
    assert abs(e[0]) == pytest.approx(1.0, abs=0.05)
    # converged to zero at its reference point (before the last 10 m, where the path
    # ends and continues straight along its end tangent)
    s = res.trace["s"]
    window = (s > s[-1] - 30.0) & (s < s[-1] - 10.0)
    assert np.max(np.abs(e[window])) < 1e-3
    # the CG is off the path on the circle by the kinematic geometry, O(l²/2R)
    if course == "circle":
        r_path = 20.0
        if tracker == "pure_pursuit":  # rear axle on the circle: CG outside
            expected = r_path - math.hypot(r_path, e2o.lr)
        else:  # front axle on the circle: CG inside
            rr = math.sqrt(r_path**2 - e2o.wheelbase**2)
            expected = r_path - math.hypot(rr, e2o.lr)
        cg = res.trace["cte"][window]
        assert np.mean(cg) == pytest.approx(expected, abs=2e-3)


@pytest.mark.parametrize("tracker", ["pure_pursuit", "stanley"])
def test_dynamic_steady_state_error_follows_understeer(e2o, tracker):
    """On the 20 m circle at 35 km/h an understeering car drifts outward (cte < 0 on a
    left circle), more so the larger K_us; the kinematic model shows no error."""
    lin = e2o.replace(tire="linear")
    more = lin.replace(cf=0.7 * lin.cf)
    assert more.understeer_gradient > lin.understeer_gradient > 0
    errors = {}
    for name, veh, model in (
        ("kin", lin, "kinematic"),
        ("lin", lin, "dynamic"),
        ("more", more, "dynamic"),
    ):
        res = run("circle", veh, tracker, 35.0, model=model)
        assert res.status == "ok"
        s = res.trace["s"]
        window = (s > s[-1] - 60.0) & (s < s[-1] - 15.0)
        errors[name] = float(np.mean(reference_cte(res, "circle", tracker, veh)[window]))
    assert abs(errors["kin"]) < 2e-3
    assert errors["lin"] < -0.05
    assert errors["more"] < errors["lin"] - 0.03


def test_saturated_command_and_params(e2o):
    with pytest.raises(ConfigError, match=r"trackers.stanley.kk: unknown parameter.*'k'"):
        TRACKERS.get("stanley")({"kk": 1.0}, e2o)
    with pytest.raises(ConfigError, match=r"trackers\.pure_pursuit\.d: must be > 0"):
        TRACKERS.get("pure_pursuit")({"d": 0.0}, e2o)
    with pytest.raises(ParamError):
        TRACKERS.get("stanley").Params(k_soft=0.0)


def test_pure_pursuit_goal_point_is_at_lookahead_distance():
    from pathbench.control.trackers.pure_pursuit import PurePursuit

    path = load_course("sinusoid").path
    for s0 in (5.0, 40.0, 90.0):
        px, py = path.position(s0, 0.4)
        gx, gy = PurePursuit.goal_point(path, px, py, s0, 0.4, 6.0)
        assert math.hypot(gx - px, gy - py) == pytest.approx(6.0, abs=1e-6)
        assert path.local_coordinates(gx, gy)[0] > s0


def test_stanley_law_by_hand(e2o):
    """δ = θ_e + atan(k e / (k_soft + v)) with e = −cte at the front axle."""
    from pathbench.control.observation import Observation
    from pathbench.model.courses import build_course

    path = build_course("straight").path
    trk = TRACKERS.get("stanley")({"k": 2.0, "k_soft": 1.0}, e2o)
    trk.reset()
    obs = Observation(
        x=10.0 - e2o.lf * math.cos(0.1), y=0.5 - e2o.lf * math.sin(0.1), yaw=0.1, vx=5.0
    )
    assert trk.steer(obs, path) == pytest.approx(-0.1 + math.atan(2.0 * -0.5 / 6.0), abs=1e-12)
