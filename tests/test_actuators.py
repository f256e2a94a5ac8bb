"""Steering actuator: delay, deadband, angle and rate limit, lag."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pathbench.model.vehicle.actuators import SteeringActuator
from pathbench.model.vehicle.params import VEHICLES


def _run(act, cmds):
    out = []
    for c in cmds:
        if c is not None:
            act.command(c)
        act.advance()
        out.append(act.delta)
    return np.array(out)


def test_transport_delay():
    veh = VEHICLES.get("e2o").replace(steer_delay=0.05, steer_tau=0.0, max_steer_rate=100.0)
    act = SteeringActuator(veh, 0.01)
    d = _run(act, [0.1] + [None] * 9)
    assert np.all(d[:5] == 0.0)
    assert d[5] == pytest.approx(0.1)


def test_first_order_lag():
    veh = VEHICLES.get("e2o").replace(steer_delay=0.0, steer_tau=0.1, max_steer_rate=100.0)
    act = SteeringActuator(veh, 0.001)
    d = _run(act, [0.05] + [None] * 99)
    assert d[99] == pytest.approx(0.05 * (1 - math.exp(-1)), rel=1e-6)


def test_rate_and_angle_limit():
    veh = VEHICLES.get("e2o").replace(steer_delay=0.0, steer_tau=0.0)
    act = SteeringActuator(veh, 0.01)
    d = _run(act, [10.0] + [None] * 300)
    rates = np.diff(np.concatenate([[0.0], d])) / 0.01
    assert rates.max() == pytest.approx(veh.max_steer_rate)
    assert d[-1] == pytest.approx(veh.max_steer)  # saturated at the angle limit
    assert d.max() <= veh.max_steer + 1e-15


def test_deadband_ignores_small_commands():
    veh = VEHICLES.get("e2o").replace(steer_delay=0.0, steer_tau=0.0, steer_deadband=0.01)
    act = SteeringActuator(veh, 0.01)
    d = _run(act, [0.005] + [None] * 20)
    assert d[-1] == 0.0
    d = _run(act, [0.02] + [None] * 20)
    assert d[-1] == pytest.approx(0.02)
    d = _run(act, [0.025] + [None] * 20)  # a change smaller than the deadband: held
    assert d[-1] == pytest.approx(0.02)


def test_ideal_steering_has_no_delay_deadband_lag_or_rate_limit():
    veh = VEHICLES.get("e2o").replace(steer_deadband=0.01)
    act = SteeringActuator(veh, 0.01, ideal=True)
    act.command(0.005)  # below the deadband, and the e2o has a 0.04 s delay
    assert act.advance() == (0.005, 0.0)  # applied over the very step it was commanded in
    act.command(0.9)  # beyond the angle limit: the only limit ideal steering keeps
    assert act.advance()[0] == pytest.approx(veh.max_steer)
