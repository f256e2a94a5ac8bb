"""Vehicle models against textbook results (Rajamani, Vehicle Dynamics and Control)."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from pathbench.model.vehicle.maneuvers import step_steer
from pathbench.model.vehicle.models import BLEND_V_HI, BicycleModel, fiala_force
from pathbench.model.vehicle.params import VEHICLES


@pytest.mark.parametrize("preset", ["e2o", "bmw320i"])
@pytest.mark.parametrize("kmh", [20.0, 50.0, 80.0])
def test_steady_state_yaw_rate_gain_linear_tires(preset, kmh):
    """r/δ = v / (L + K_us v²) (Rajamani eq. 3.17, per-axle stiffness) within 0.5 %."""
    veh = VEHICLES.get(preset).replace(tire="linear")
    v = kmh / 3.6
    delta = math.radians(1.0)
    tr = step_steer(veh, v, delta, 12.0, ideal_steer=True)
    gain = tr["yaw_rate"][-1] / delta
    theory = v / (veh.wheelbase + veh.understeer_gradient * v * v)
    assert gain == pytest.approx(theory, rel=5e-3)
    # and the simulated steady state really is steady
    assert abs(tr["yaw_rate"][-1] - tr["yaw_rate"][-100]) < 1e-6
    # steady lateral acceleration is v r on a circle
    assert tr["lat_accel"][-1] == pytest.approx(v * tr["yaw_rate"][-1], rel=1e-4)


def test_understeer_gradient_matches_hand_computation():
    veh = VEHICLES.get("e2o")
    k = veh.mass * (veh.lr / veh.cf - veh.lf / veh.cr) / (veh.lf + veh.lr)
    assert veh.understeer_gradient == pytest.approx(k, rel=1e-12)
    assert k > 0  # the e2o preset understeers
    # the yaw-rate gain peaks at the characteristic speed (d/dv of v/(L+Kv²) = 0)
    vs = np.linspace(1.0, 60.0, 20001)
    gains = [veh.yaw_rate_gain(v) for v in vs]
    assert vs[int(np.argmax(gains))] == pytest.approx(veh.characteristic_speed, abs=0.01)
    assert veh.critical_speed is None


def test_commonroad_bmw_is_neutral_steer():
    """CommonRoad vehicle 2 has C_Sf = C_Sr, so its linear bicycle is neutral steer."""
    bmw = VEHICLES.get("bmw320i")
    assert abs(bmw.understeer_gradient) < 1e-7
    assert bmw.mass == 1093.3 and bmw.iz == 1791.6 and bmw.lf == 1.156
    assert bmw.cf == pytest.approx(1.0489 * 20.89 * bmw.fz_front, rel=1e-6)


def test_fiala_equals_linear_at_small_slip_and_caps_at_mu_fz():
    c, fz, mu = 50_000.0, 4000.0, 0.9
    for alpha in (1e-5, -1e-5, 1e-4):
        assert fiala_force(alpha, c, fz, mu) == pytest.approx(c * alpha, rel=2e-3)
    alphas = np.linspace(-0.6, 0.6, 2001)
    forces = np.array([fiala_force(a, c, fz, mu) for a in alphas])
    assert np.max(np.abs(forces)) == pytest.approx(mu * fz, rel=1e-12)
    assert np.all(np.abs(forces) <= mu * fz * (1 + 1e-12))
    assert np.all(np.diff(forces) >= -1e-9)  # monotone
    # saturates at tan α = 3 μ Fz / C and stays there
    a_sl = math.atan(3 * mu * fz / c)
    assert fiala_force(a_sl * 1.01, c, fz, mu) == mu * fz
    assert fiala_force(0.5 * a_sl, c, fz, mu) < mu * fz


def test_saturating_tire_limits_lateral_acceleration():
    """With the Fiala tyre a hard step steer cannot exceed about μ g of lateral acceleration."""
    veh = VEHICLES.get("e2o")
    tr = step_steer(veh, 20.0, math.radians(10.0), 6.0, ideal_steer=True)
    ay = np.max(np.abs(tr["lat_accel"]))
    assert ay <= veh.mu * 9.80665 * 1.02
    lin = step_steer(veh.replace(tire="linear"), 20.0, math.radians(10.0), 6.0, ideal_steer=True)
    assert np.max(np.abs(lin["lat_accel"])) > 1.5 * ay  # the linear tyre does not saturate


def test_same_as_linear_model_at_small_steer():
    veh = VEHICLES.get("e2o")
    a = step_steer(veh, 15.0, math.radians(0.05), 5.0, ideal_steer=True)
    b = step_steer(veh.replace(tire="linear"), 15.0, math.radians(0.05), 5.0, ideal_steer=True)
    assert a["yaw_rate"][-1] == pytest.approx(b["yaw_rate"][-1], rel=1e-3)
    assert a["yaw_rate"][-1] < b["yaw_rate"][-1]  # the brush tyre is softer than linear


@pytest.mark.parametrize("model", ["dynamic", "kinematic"])
def test_kinematic_limit_radius(model):
    """At 1 m/s the rear axle drives a circle of radius L / tan δ (within 1 %)."""
    veh = VEHICLES.get("e2o")
    delta = math.radians(15.0)
    tr = step_steer(veh, 1.0, delta, 40.0, ideal_steer=True, t_step=0.0, model=model)
    xr = tr["x"] - veh.lr * np.cos(tr["yaw"])
    yr = tr["y"] - veh.lr * np.sin(tr["yaw"])
    # fit a circle to the rear-axle path (algebraic least squares)
    a = np.column_stack([xr, yr, np.ones_like(xr)])
    b = xr**2 + yr**2
    cx, cy, c = np.linalg.lstsq(a, b, rcond=None)[0]
    radius = math.sqrt(c + (cx / 2) ** 2 + (cy / 2) ** 2)
    assert radius == pytest.approx(veh.wheelbase / math.tan(delta), rel=0.01)


def test_start_from_rest_is_finite_and_silent():
    veh = VEHICLES.get("e2o")
    m = BicycleModel(veh)
    st = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for k in range(1500):
            delta = 0.3 * math.sin(0.01 * k)
            st = m.step(*st, delta, 0.0, 1500.0 if k < 1000 else -5000.0, 0.01)
            assert all(math.isfinite(v) for v in st)
    assert st[3] >= 0.0  # braking to a stop never reverses


def test_blend_is_continuous_across_speeds():
    """The low-speed blend has no jump: derivatives change smoothly with vx."""
    veh = VEHICLES.get("e2o")
    m = BicycleModel(veh)
    vs = np.linspace(0.5, BLEND_V_HI + 0.5, 400)
    d = np.array([m.deriv(0, 0, 0, v, 0.02 * v, 0.05 * v, 0.05, 0.0, 0.0) for v in vs])
    jumps = np.abs(np.diff(d, axis=0)).max(axis=0)
    assert jumps.max() < 0.05


def test_power_cap_and_brake_stop():
    from pathbench.model.vehicle.actuators import Powertrain

    veh = VEHICLES.get("e2o")
    pt = Powertrain(veh, 0.01)
    assert pt.demand(1.0, 1.0) == veh.max_drive_force
    assert pt.demand(1.0, 20.0) == pytest.approx(veh.max_drive_power / 20.0)
    assert pt.demand(-1.0, 5.0) == -veh.max_brake_force
    # first-order lag: after one time constant 63.2 % of a step
    n = round(veh.powertrain_tau / 0.01)
    for _ in range(n):
        f = pt.advance(0.5, 1.0)
    assert f == pytest.approx((1 - math.exp(-1)) * 0.5 * veh.max_drive_force, rel=1e-9)


def _linear_single_track(veh, v, steer, dt, hold):
    """Independent check: the linear single-track model (Rajamani eq. 2.31, states vy, r,
    constant vx, per-axle stiffness) driven by the recorded angles, discretised exactly by
    the matrix exponential: each sample's angle held over its step (``hold="zero"``, ideal
    steering) or moving linearly to the next sample's (``"first"``, a rate-limited lag)."""
    from scipy.linalg import expm

    m, iz, lf, lr, cf, cr = veh.mass, veh.iz, veh.lf, veh.lr, veh.cf, veh.cr
    a = np.array(
        [
            [-(cf + cr) / (m * v), -v - (cf * lf - cr * lr) / (m * v)],
            [-(cf * lf - cr * lr) / (iz * v), -(cf * lf**2 + cr * lr**2) / (iz * v)],
        ]
    )
    b = np.array([cf / m, cf * lf / iz])
    # states (vy, r, δ, δ̇) with δ̇ constant over a step
    big = np.zeros((4, 4))
    big[:2, :2], big[:2, 2], big[2, 3] = a, b, 1.0
    phi = expm(big * dt)
    x = np.zeros(2)
    r = [0.0]
    for k in range(len(steer) - 1):
        rate = (steer[k + 1] - steer[k]) / dt if hold == "first" else 0.0
        x = phi[:2, :2] @ x + phi[:2, 2] * steer[k] + phi[:2, 3] * rate
        r.append(x[1])
    return np.array(r)


@pytest.mark.parametrize("ideal", [True, False])
def test_recorded_steer_is_the_angle_applied_over_its_step(e2o, ideal):
    """The row's `steer` is what moves the car over the following step: an independent
    linear single-track model driven by the recorded angles reproduces the yaw rate, and
    with ideal steering the car first moves one step after the step command."""
    veh = e2o.replace(tire="linear")
    v, dt = 50 / 3.6, 0.01
    out = step_steer(veh, v, math.radians(0.5), 3.0, dt=dt, ideal_steer=ideal)
    r_lin = _linear_single_track(veh, v, out["steer"], dt, "zero" if ideal else "first")
    r_ss = abs(out["yaw_rate"][-1])
    assert np.max(np.abs(out["yaw_rate"] - r_lin)) < 2e-3 * r_ss
    if ideal:
        k = int(round(0.5 / dt))
        assert out["steer"][k] == pytest.approx(math.radians(0.5))  # no delay, recorded at once
        assert out["steer"][k - 1] == 0.0
        assert out["yaw_rate"][k] == 0.0 and out["yaw_rate"][k + 1] > 0.0
