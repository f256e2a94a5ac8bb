"""Lateral trackers. Each module registers itself in :data:`TRACKERS` on import.

Every tracker is imported here so that spawned worker processes see them all.
"""

from pathbench.control.trackers import (  # noqa: F401  (registration)
    lqr,
    mpc,
    pid,
    pure_pursuit,
    rear_wheel_feedback,
    stanley,
)
from pathbench.control.trackers.base import TRACKERS, Observation, Reference, Tracker

__all__ = ["TRACKERS", "Observation", "Reference", "Tracker"]
