"""What a controller sees: the :class:`Observation` of the vehicle at one control instant.

Both lateral trackers and speed controllers read it; it sits below both so that
neither imports the other.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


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
