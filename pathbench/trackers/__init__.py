"""Lateral trackers. Each module registers itself in :data:`TRACKERS` on import.

Every tracker is imported here so that spawned worker processes see them all.
"""

from pathbench.trackers import lqr, mpc, pid, pure_pursuit, stanley  # noqa: F401  (registration)
from pathbench.trackers.base import TRACKERS, Observation, Reference, Tracker

__all__ = ["TRACKERS", "Observation", "Reference", "Tracker"]
