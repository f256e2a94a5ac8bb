"""Speed controllers. Each module registers itself in :data:`SPEED_CONTROLLERS`."""

from pathbench.control.speed import adaptive_pid, pid  # noqa: F401  (registration)
from pathbench.control.speed.base import SPEED_CONTROLLERS, SpeedController

__all__ = ["SPEED_CONTROLLERS", "SpeedController"]
