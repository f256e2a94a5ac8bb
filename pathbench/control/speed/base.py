"""What every longitudinal (speed) controller is.

A speed controller is a class registered in :data:`SPEED_CONTROLLERS` with a
nested frozen dataclass ``Params``, constructed as ``Controller(params, vehicle)``.
:meth:`SpeedController.command` returns throttle/brake in [−1, 1] (negative
brakes) at the control rate.
"""

from __future__ import annotations

from typing import Any, ClassVar

from pathbench.control.observation import Observation
from pathbench.core.config import build
from pathbench.core.registry import Registry
from pathbench.model.vehicle.params import VehicleParams

SPEED_CONTROLLERS: Registry[type[SpeedController]] = Registry("speed controller")


class SpeedController:
    """Base class of speed controllers.

    Parameters
    ----------
    params
        An instance of the subclass's ``Params`` (or a mapping to check and convert).
    vehicle
        The vehicle's nominal parameters.
    """

    Params: ClassVar[type]
    registry_name: ClassVar[str] = ""

    def __init__(self, params: Any, vehicle: VehicleParams) -> None:
        if not isinstance(params, self.Params):
            params = build(self.Params, params, prefix=f"speed_controller.{self.registry_name}")
        self.params = params
        self.vehicle = vehicle

    def reset(self, u0: float = 0.0) -> None:
        """Start so that the output is ``u0`` at zero error (a bumpless rolling start)."""
        raise NotImplementedError

    def command(self, v_ref: float, obs: Observation, dt: float) -> float:
        """Throttle/brake in [−1, 1] for reference speed ``v_ref`` [m/s]; ``dt`` [s]."""
        raise NotImplementedError

    def stats(self) -> dict[str, float]:
        """Extra per-run figures for the metrics."""
        return {}

    def trace_columns(self) -> dict[str, Any]:
        """Extra trace columns, one value per control sample (e.g. adaptive gains)."""
        return {}
