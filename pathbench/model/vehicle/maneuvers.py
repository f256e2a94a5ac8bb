"""Open-loop manoeuvres for checking a vehicle model against data or textbooks."""

from __future__ import annotations

import math

import numpy as np

from pathbench.model.vehicle.actuators import SteeringActuator
from pathbench.model.vehicle.models import BicycleModel, ModelName
from pathbench.model.vehicle.params import VehicleParams

STEP_STEER_UNITS = {
    "t": "s",
    "x": "m",
    "y": "m",
    "yaw": "rad",
    "vx": "m/s",
    "vy": "m/s",
    "yaw_rate": "rad/s",
    "steer": "rad",
    "lat_accel": "m/s^2",
}


def step_steer(
    vehicle: VehicleParams,
    speed: float,
    steer: float,
    duration: float,
    *,
    dt: float = 0.01,
    t_step: float = 0.5,
    ideal_steer: bool = False,
    model: ModelName = "dynamic",
) -> dict[str, np.ndarray]:
    """Step-steer at constant forward speed.

    The forward speed is held by an ideal longitudinal loop (``v̇x = 0``), the
    steering command steps from 0 to ``steer`` at ``t_step`` and reaches the
    wheels through the actuator model (or at once with ``ideal_steer``).

    Parameters
    ----------
    vehicle
        The vehicle.
    speed
        Forward speed [m/s] (≥ 0).
    steer
        Road-wheel steering command after the step [rad].
    duration
        Length of the manoeuvre [s].
    dt
        Integration step [s].
    t_step
        Time of the steering step [s].
    ideal_steer
        Bypass the steering actuator's delay, lag and rate limit.
    model
        ``dynamic`` or ``kinematic``.

    Returns
    -------
    dict
        Arrays ``t, x, y, yaw, vx, vy, yaw_rate, steer, lat_accel`` (SI units,
        see :data:`STEP_STEER_UNITS`), one sample per step.
    """
    if speed < 0 or duration <= 0 or dt <= 0:
        raise ValueError("speed must be >= 0 and duration, dt > 0")
    m = BicycleModel(vehicle, model, hold_speed=True)
    act = SteeringActuator(vehicle, dt, ideal=ideal_steer)
    act.reset(0.0)
    n = int(math.ceil(duration / dt)) + 1
    out = {k: np.empty(n) for k in STEP_STEER_UNITS}
    x = y = yaw = vy = r = 0.0
    vx = speed
    commanded = False
    for k in range(n):
        t = k * dt
        if not commanded and t >= t_step - 1e-12:
            act.command(steer)
            commanded = True
        d, rate = act.advance()  # the angle applied over this step is the one recorded
        dv = m.deriv(x, y, yaw, vx, vy, r, d, 0.0, 0.0)
        for name, val in (
            ("t", t),
            ("x", x),
            ("y", y),
            ("yaw", yaw),
            ("vx", vx),
            ("vy", vy),
            ("yaw_rate", r),
            ("steer", d),
            ("lat_accel", dv[4] + vx * r),
        ):
            out[name][k] = val
        x, y, yaw, vx, vy, r = m.step(x, y, yaw, vx, vy, r, d, rate, 0.0, dt)
    return out
