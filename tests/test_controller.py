"""The stepping API (pathbench.Controller) against simulate: the same controllers stepped by
a loop of one's own on pathbench's own plant give simulate's trace bit for bit."""

from __future__ import annotations

import numpy as np
import pytest

import pathbench as pb
from pathbench.model.vehicle.actuators import Powertrain, SteeringActuator, resistance_force
from pathbench.model.vehicle.models import BicycleModel
from pathbench.sim.loop import simulate
from pathbench.sim.runspec import RunSpec


def own_loop(ctrl: pb.Controller, spec: RunSpec) -> dict[str, np.ndarray]:
    """A user's loop: pathbench's bicycle, steering actuator and powertrain as the plant,
    stepped at the simulation step, the controller asked once per control period with the
    true state (the closed loop's order: sense, control, actuate, integrate)."""
    cfg, car, path = spec.sim, spec.plant or spec.vehicle, spec.course.path
    model = BicycleModel(car, cfg.model)
    steer, pt = SteeringActuator(car, cfg.dt, ideal=cfg.ideal_steer), Powertrain(car, cfg.dt)
    x, y = path.position(0.0, cfg.initial_offset)
    yaw = path.heading(0.0) + cfg.initial_heading
    vx, vy, r = ctrl.reference_speed(0.0), 0.0, 0.0  # a rolling start
    pt.reset(resistance_force(car, vx))
    steer.reset(0.0)
    ctrl.reset(speed=vx)
    rows, u, k = [], 0.0, 0
    while k < 100_000:
        if k % cfg.steps_per_control == 0:
            obs = {
                "t": k * cfg.dt,
                "x": x,
                "y": y,
                "yaw": yaw,
                "vx": vx,
                "vy": vy,
                "yaw_rate": r,
                "steer": steer.delta,
            }
            d, u = ctrl.step(obs)
            if ctrl.done:
                break
            steer.command(d)
            delta, ddelta = steer.advance()
            rows.append((obs["t"], ctrl.s, x, y, yaw, vx, ctrl.cte, d, delta, u, ctrl.v_ref))
        else:
            delta, ddelta = steer.advance()
        fx = pt.advance(u, vx)
        x, y, yaw, vx, vy, r = model.step(x, y, yaw, vx, vy, r, delta, ddelta, fx, cfg.dt)
        k += 1
    names = ("t", "s", "x", "y", "yaw", "vx", "cte", "steer_cmd", "steer", "throttle", "v_ref")
    return dict(zip(names, np.array(rows).T, strict=True))


@pytest.mark.parametrize(
    ("tracker", "course", "speed", "sim"),
    [
        ("stanley", "lane_change", 20, {"initial_offset": 0.5}),
        ("pure_pursuit", "circle", 35, {}),
        ("pid", "sinusoid", 10, {}),
        ("lqr", "lane_change", 35, {}),
        ("mpc", "lane_change", 20, {"initial_offset": 0.3}),
        ("rear_wheel_feedback", "circle", 20, {"ideal_steer": True}),
    ],
)
def test_stepped_from_ones_own_loop_it_is_simulate_bit_for_bit(tracker, course, speed, sim):
    spec = RunSpec.create(course=course, speed_kmh=speed, tracker=tracker, sim=sim)
    ctrl = pb.Controller(tracker=tracker, vehicle="e2o", course=course, speed_kmh=speed, sim=sim)
    mine = own_loop(ctrl, spec)
    ref = simulate(spec)
    assert ref.status == "ok"
    tr = ref.trace
    assert len(mine["t"]) == len(tr["t"])
    for col in ("t", "s", "x", "y", "yaw", "vx", "cte", "steer_cmd", "steer", "throttle", "v_ref"):
        np.testing.assert_array_equal(mine[col], tr[col], err_msg=col)


def test_a_speed_profile_by_distance_is_looked_up_at_the_cg_reached():
    """A curvature profile gives v_ref by the arc length reached, as simulate's loop does."""
    prof = ("curvature", {"a_lat_max": 2.0})
    spec = RunSpec.create(course="circle", speed_kmh=40, tracker="stanley", profile=prof)
    ctrl = pb.Controller(tracker="stanley", course="circle", speed_kmh=40, profile=dict([prof]))
    mine, tr = own_loop(ctrl, spec), simulate(spec).trace  # the campaign's form of a profile
    np.testing.assert_array_equal(mine["v_ref"], tr["v_ref"])
    np.testing.assert_array_equal(mine["throttle"], tr["throttle"])
    assert mine["v_ref"].max() < 40 / 3.6 - 1.0  # the profile slows the car on the circle


def test_reset_starts_a_second_run_that_equals_the_first():
    ctrl = pb.Controller(tracker="lqr", course="lane_change", speed_kmh=20)
    spec = RunSpec.create(course="lane_change", speed_kmh=20, tracker="lqr")
    a, b = own_loop(ctrl, spec), own_loop(ctrl, spec)
    for col in a:
        np.testing.assert_array_equal(a[col], b[col], err_msg=col)


def test_the_command_is_saturated_and_a_bad_observation_is_named():
    ctrl = pb.Controller(tracker="stanley", course="straight", speed_kmh=20)
    d, _ = ctrl.step(
        {
            "t": 0.0,
            "x": 0.0,
            "y": -3.0,
            "yaw": -1.0,
            "vx": 1.0,
            "vy": 0.0,
            "yaw_rate": 0.0,
            "steer": 0.0,
        }
    )
    assert d == pytest.approx(ctrl.vehicle.max_steer)
    with pytest.raises(KeyError, match="yaw_rate"):
        ctrl.step({"t": 0.0, "x": 0.0, "y": 0.0, "yaw": 0.0, "vx": 1.0, "vy": 0.0, "steer": 0.0})
    assert ctrl.cte == pytest.approx(-3.0)  # the refused step left the last projection
