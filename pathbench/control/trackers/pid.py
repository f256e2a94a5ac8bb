"""PID on the cross-track error of the CG (the paper's PID steering law).

::

    δ = −(Kp e + Ki ∫e dt + Kd ė_f)

with ``e`` the CG cross-track error (positive left, hence the minus sign: a car
left of the path steers right). Discrete form at the control period ``Δt``:
the integral is a forward sum, the derivative is taken on the measurement and
low-pass filtered with time constant ``tf`` (``ė_f ← ė_f + Δt/(tf + Δt) (Δe/Δt − ė_f)``;
``tf = 0`` is the raw difference). Anti-windup by conditional integration: the
integral does not grow while the command is saturated at ±max_steer in the
direction the error pushes it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from pathbench.control.trackers.base import TRACKERS, LawTracker
from pathbench.core.config import require
from pathbench.model.path_kernels import project


def pid_law(tp: np.ndarray, ts: np.ndarray, pk: tuple, ob: np.ndarray) -> float:
    """The law (``tp = [kp, ki, kd, tf, dt, max_steer]``, ``ts[2:6] = [integral, previous
    error, 1 once there is one, filtered derivative]``; :data:`~.base.LAW_SIGNATURE`)."""
    segs, s0, meta, gs, gx, gy, _ = pk
    x, y = ob[0], ob[1]
    kp, ki, kd, tf, dt, limit = tp[0], tp[1], tp[2], tp[3], tp[4], tp[5]
    s, e, _, _, _, _ = project(segs, s0, meta, gs, gx, gy, x, y, ts[0], True)
    ts[0] = s
    if ts[4] != 0.0:
        raw = (e - ts[3]) / dt
        ts[5] += dt / (tf + dt) * (raw - ts[5])
    ts[3] = e
    ts[4] = 1.0
    integral = ts[2] + e * dt
    delta = -(kp * e + ki * integral + kd * ts[5])
    saturated = abs(delta) >= limit and math.copysign(1.0, delta) == -math.copysign(1.0, e)
    if not saturated:
        ts[2] = integral
    return delta


@TRACKERS.register("pid")
class PIDSteer(LawTracker):
    """PID steering on the CG cross-track error."""

    law = staticmethod(pid_law)
    law_state = 6

    @dataclass(frozen=True)
    class Params:
        kp: float = field(
            default=0.1,
            metadata={"doc": "proportional gain", "unit": "rad/m", "tune": (0.01, 1.0, "log")},
        )
        ki: float = field(
            default=0.03,
            metadata={"doc": "integral gain", "unit": "rad/(m s)", "tune": (0.003, 0.3, "log")},
        )
        kd: float = field(
            default=0.1,
            metadata={"doc": "derivative gain", "unit": "rad s/m", "tune": (0.01, 1.0, "log")},
        )
        tf: float = field(
            default=0.05, metadata={"doc": "derivative filter time constant", "unit": "s"}
        )

        def __post_init__(self) -> None:
            require(self, non_negative=("kp", "ki", "kd", "tf"))

    def law_params(self) -> np.ndarray:
        p = self.params
        return np.array([p.kp, p.ki, p.kd, p.tf, self.dt, self.vehicle.max_steer])
