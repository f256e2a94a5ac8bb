"""What every lateral tracker is and sees.

A tracker is a class registered in :data:`TRACKERS` with a nested frozen
dataclass ``Params`` (its gains, with defaults), constructed as
``Tracker(params, vehicle)``. The simulator calls :meth:`Tracker.reset` once and
then :meth:`Tracker.steer` at the control rate; it returns the road-wheel angle
command [rad], which the simulator saturates at the vehicle's limit.

Trackers see only an :class:`Observation` and the :class:`~pathbench.model.path.Path`;
they know nothing of campaigns, files or the simulator's internals. Each tracker
chooses its own reference point (pure pursuit: rear axle; Stanley: front axle;
PID/LQR: CG) and projects it on the path itself with :meth:`Tracker.project`,
which keeps the search hint between calls.
"""

from __future__ import annotations

from typing import Any, ClassVar

from pathbench.control.observation import Observation
from pathbench.core.config import build
from pathbench.core.registry import Registry
from pathbench.model.path import Path, Projection
from pathbench.model.vehicle.params import VehicleParams

#: The projection result a tracker works with.
Reference = Projection

TRACKERS: Registry[type[Tracker]] = Registry("tracker")

__all__ = ["TRACKERS", "Observation", "Reference", "Tracker"]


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

    Examples
    --------
    A law of one's own — heading error plus half the cross-track error — run in the closed
    loop on the lane change at 20 km/h from 0.5 m off the path (register it with
    ``@TRACKERS.register("name")`` to use it in campaigns: docs/tutorial.md):

    >>> import dataclasses, math
    >>> import pathbench as pb
    >>> from pathbench.control.speed import SPEED_CONTROLLERS
    >>> from pathbench.control.trackers.base import Tracker
    >>> class HeadingP(Tracker):
    ...     @dataclasses.dataclass(frozen=True)
    ...     class Params:
    ...         k: float = 1.0  # [1/s]
    ...     def steer(self, obs, path):
    ...         ref = self.project(obs.x, obs.y, path)
    ...         e = math.atan2(math.sin(obs.yaw - ref.heading), math.cos(obs.yaw - ref.heading))
    ...         return -self.params.k * e - 0.5 * ref.cte
    >>> car = pb.load_vehicle("e2o")
    >>> pid = SPEED_CONTROLLERS.get("pid")
    >>> res = pb.closed_loop(pb.load_course("lane_change"), car, HeadingP(HeadingP.Params(), car),
    ...                      pid(pid.Params(), car), 20 / 3.6, pb.SimSettings(initial_offset=0.5))
    >>> res.status, res.metrics["completion"], round(res.metrics["rms_cte"], 3)  # [m]
    ('ok', 1.0, 0.09)
    """

    Params: ClassVar[type]
    registry_name: ClassVar[str] = ""
    #: rough cost of one control step relative to a closed-form law (dispatch order only)
    relative_cost: ClassVar[float] = 1.0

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
