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

from pathbench.control.trackers.base import TRACKERS, Observation, Tracker
from pathbench.core.config import require
from pathbench.model.path import Path


@TRACKERS.register("pid")
class PIDSteer(Tracker):
    """PID steering on the CG cross-track error."""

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

    def reset(self) -> None:
        super().reset()
        self._integral = 0.0
        self._e_prev: float | None = None
        self._de = 0.0

    def steer(self, obs: Observation, path: Path) -> float:
        p = self.params
        dt = self.dt
        e = self.project(obs.x, obs.y, path).cte
        if self._e_prev is not None:
            raw = (e - self._e_prev) / dt
            self._de += dt / (p.tf + dt) * (raw - self._de)
        self._e_prev = e
        limit = self.vehicle.max_steer
        integral = self._integral + e * dt
        delta = -(p.kp * e + p.ki * integral + p.kd * self._de)
        saturated = abs(delta) >= limit and math.copysign(1.0, delta) == -math.copysign(1.0, e)
        if not saturated:
            self._integral = integral
        return delta
