"""PID speed controller (paper eqs. 1–2).

::

    u = u0 + Kp e + Ki Σ e Δt − Kd Δv/Δt,   e = v_ref − v,   u ∈ [−1, 1]

Derivative on the measurement (no kick on reference steps). Anti-windup by
conditional integration: the integral does not grow while the output is
saturated in the direction of the error. ``u0`` is set by :meth:`reset` for a
bumpless rolling start (the throttle that holds the initial speed).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from pathbench.control.observation import Observation
from pathbench.control.speed.base import SPEED_CONTROLLERS, SpeedController
from pathbench.core.config import require


def pid_output(
    u0: float, kp: float, ki: float, e: float, integral: float, dt: float, d_term: float
) -> tuple[float, float]:
    """One step of the saturated PID law with conditional integration.

    ``u = u0 + kp e + ki (Σe Δt) + d_term``, clipped to [−1, 1]; the integral grows only
    while the output is not saturated in the direction of the error. Returns
    ``(u, new integral)``. Shared by the ``pid`` and ``adaptive_pid`` controllers and by
    the gain design in :mod:`pathbench.longitudinal.identify`, so all three use one law.
    """
    u = u0 + kp * e + ki * (integral + e * dt) + d_term
    if (u < 1.0 or e < 0.0) and (u > -1.0 or e > 0.0):
        integral += e * dt
    else:
        u = u0 + kp * e + ki * integral + d_term
    return (1.0 if u > 1.0 else (-1.0 if u < -1.0 else u)), integral


def pid_speed_law(sp: np.ndarray, ss: np.ndarray, v_ref: float, v: float, dt: float) -> float:
    """One command of the ``pid`` controller: ``sp = [kp, ki, kd]``, ``ss = [u0, integral,
    previous speed, 1 once there is one]`` (the function the compiled loop runs)."""
    e = v_ref - v
    dv = 0.0 if ss[3] == 0.0 else (v - ss[2]) / dt
    ss[2] = v
    ss[3] = 1.0
    u, ss[1] = pid_output(ss[0], sp[0], sp[1], e, ss[1], dt, -sp[2] * dv)
    return u


SPEED_LAW_SIGNATURE = "float64(float64[::1], float64[::1], float64, float64, float64)"
PID_OUTPUT_SIGNATURE = "UniTuple(float64, 2)(" + ", ".join(["float64"] * 7) + ")"


@SPEED_CONTROLLERS.register("pid")
class PIDSpeed(SpeedController):
    """Fixed-gain PID on speed error."""

    @dataclass(frozen=True)
    class Params:
        kp: float = field(default=0.5, metadata={"doc": "proportional gain", "unit": "1/(m/s)"})
        ki: float = field(default=0.1, metadata={"doc": "integral gain", "unit": "1/m"})
        kd: float = field(default=0.0, metadata={"doc": "derivative gain", "unit": "s/(m/s)"})

        def __post_init__(self) -> None:
            require(self, non_negative=("kp", "ki", "kd"))

    def reset(self, u0: float = 0.0) -> None:
        p = self.params
        self.sp = np.array([p.kp, p.ki, p.kd])
        self.ss = np.array([u0, 0.0, 0.0, 0.0])

    def command(self, v_ref: float, obs: Observation, dt: float) -> float:
        return pid_speed_law(self.sp, self.ss, v_ref, obs.vx, dt)
