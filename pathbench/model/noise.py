"""Measurement noise on what the controllers see.

White Gaussian noise, drawn independently at every control instant from a
generator seeded by the job, is added to the observation handed to the tracker
and the speed controller; the simulated car itself is unaffected. All standard
deviations in SI units. (Sensor models with bias and rates and an EKF are a
separate, richer layer.)
"""

from __future__ import annotations

from dataclasses import dataclass, field

from pathbench.core.config import require


@dataclass(frozen=True)
class NoiseSpec:
    """Standard deviations of observation noise (0 = exact)."""

    position_std: float = field(default=0.0, metadata={"doc": "x and y each", "unit": "m"})
    heading_std: float = field(default=0.0, metadata={"doc": "yaw", "unit": "rad"})
    speed_std: float = field(default=0.0, metadata={"doc": "vx", "unit": "m/s"})
    yaw_rate_std: float = field(default=0.0, metadata={"doc": "yaw rate", "unit": "rad/s"})

    def __post_init__(self) -> None:
        require(self, non_negative=("position_std", "heading_std", "speed_std", "yaw_rate_std"))

    @property
    def active(self) -> bool:
        """True if any standard deviation is non-zero."""
        return any((self.position_std, self.heading_std, self.speed_std, self.yaw_rate_std))
