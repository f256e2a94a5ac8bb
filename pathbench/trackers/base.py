"""What every lateral tracker is and sees.

A tracker is a class registered in :data:`TRACKERS` with a nested frozen
dataclass ``Params`` (its gains, with defaults), constructed as
``Tracker(params, vehicle)``. The simulator calls :meth:`Tracker.reset` once and
then :meth:`Tracker.steer` at the control rate; it returns the road-wheel angle
command [rad], which the simulator saturates at the vehicle's limit.

Trackers see only an :class:`Observation` and the :class:`~pathbench.path.Path`;
they know nothing of campaigns, files or the simulator's internals. Each tracker
chooses its own reference point (pure pursuit: rear axle; Stanley: front axle;
PID/LQR: CG) and projects it on the path itself with :meth:`Tracker.project`,
which keeps the search hint between calls.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

from pathbench.config import build
from pathbench.path import Path, Projection
from pathbench.registry import Registry
from pathbench.vehicle.params import VehicleParams

#: The projection result a tracker works with.
Reference = Projection

TRACKERS: Registry[type[Tracker]] = Registry("tracker")


@dataclass(slots=True)
class Observation:
    """The vehicle state a controller sees at one control instant (SI units, CG).

    The simulator updates one instance in place; do not keep references to it.

    Attributes
    ----------
    t : float
        Time [s].
    x, y : float
        CG position [m].
    yaw : float
        Heading [rad] (not wrapped).
    vx, vy : float
        Body-frame velocity [m/s].
    yaw_rate : float
        [rad/s].
    steer : float
        Measured road-wheel angle [rad].
    v_ref : float
        Reference speed [m/s].
    """

    t: float = 0.0
    x: float = 0.0
    y: float = 0.0
    yaw: float = 0.0
    vx: float = 0.0
    vy: float = 0.0
    yaw_rate: float = 0.0
    steer: float = 0.0
    v_ref: float = 0.0

    @property
    def speed(self) -> float:
        """Speed over ground [m/s]."""
        return math.hypot(self.vx, self.vy)


class Tracker:
    """Base class of lateral trackers.

    Parameters
    ----------
    params
        An instance of the subclass's ``Params`` dataclass (or a mapping, which
        is checked and converted).
    vehicle
        The vehicle the tracker is designed for (its nominal parameters).
    dt
        Control period [s].
    """

    Params: ClassVar[type]
    registry_name: ClassVar[str] = ""

    def __init__(self, params: Any, vehicle: VehicleParams, dt: float = 0.02) -> None:
        if not isinstance(params, self.Params):
            params = build(self.Params, params, prefix=f"trackers.{self.registry_name}")
        self.params = params
        self.vehicle = vehicle
        self.dt = dt
        self._hint: float | None = 0.0

    def reset(self) -> None:
        """Forget all state (called before each run).

        The projection hint restarts at ``s = 0``: every run starts at the course's start.
        """
        self._hint = 0.0

    def project(self, x: float, y: float, path: Path) -> Reference:
        """Project a reference point on the path, keeping the search hint."""
        ref = path.project(x, y, self._hint)
        self._hint = ref.s
        return ref

    def steer(self, obs: Observation, path: Path) -> float:
        """Road-wheel angle command [rad] for this control instant."""
        raise NotImplementedError

    def stats(self) -> dict[str, float]:
        """Extra per-run figures for the metrics (e.g. solver fall-backs)."""
        return {}
