"""Pure pursuit (Coulter 1992), reference point: rear-axle centre.

Look-ahead distance ``L_d = k·v + d`` (the paper's final law). The goal point
is the point ahead on the path at Euclidean distance ``L_d`` from the rear axle;
with ``α`` the angle of the goal point relative to the vehicle heading, the
steering angle that drives the rear axle on a circle through it is::

    δ = atan(2 L sin α / L_d)

(Coulter, "Implementation of the Pure Pursuit Path Tracking Algorithm",
CMU-RI-TR-92-01; Snider 2009, eq. 3.2). If the path is farther than ``L_d``
(no intersection), the closest path point is the goal.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from pathbench.control.trackers.base import TRACKERS, Observation, Tracker
from pathbench.core.config import require
from pathbench.model.path import Path


@TRACKERS.register("pure_pursuit")
class PurePursuit(Tracker):
    """Pure pursuit with speed-proportional look-ahead, from the rear axle."""

    @dataclass(frozen=True)
    class Params:
        k: float = field(
            default=0.3,
            metadata={
                "doc": "look-ahead gain, L_d = k v + d",
                "unit": "s",
                "tune": (0.03, 3.0, "log"),
            },
        )
        d: float = field(
            default=2.0,
            metadata={
                "doc": "minimum look-ahead distance",
                "unit": "m",
                "tune": (0.2, 20.0, "log"),
            },
        )

        def __post_init__(self) -> None:
            require(self, positive=("d",), non_negative=("k",))

    def steer(self, obs: Observation, path: Path) -> float:
        p = self.params
        c, s = math.cos(obs.yaw), math.sin(obs.yaw)
        lr = self.vehicle.lr
        xr, yr = obs.x - lr * c, obs.y - lr * s
        ref = self.project(xr, yr, path)
        ld = p.k * max(obs.vx, 0.0) + p.d
        goal = self.goal_point(path, xr, yr, ref.s, ref.cte, ld)
        alpha = math.atan2(goal[1] - yr, goal[0] - xr) - obs.yaw
        return math.atan2(2.0 * self.vehicle.wheelbase * math.sin(alpha), ld)

    @staticmethod
    def goal_point(
        path: Path, px: float, py: float, s0: float, cte: float, ld: float
    ) -> tuple[float, float]:
        """Path point ahead of ``s0`` at distance ``ld`` from ``(px, py)`` (Newton on s)."""
        if abs(cte) >= ld:
            return path.position(s0)
        s = s0 + math.sqrt(ld * ld - cte * cte)
        ld2 = ld * ld
        for _ in range(5):
            x, y, th, _ = path.evaluate(s)
            dx, dy = x - px, y - py
            g = dx * dx + dy * dy - ld2
            gp = 2.0 * (dx * math.cos(th) + dy * math.sin(th))
            if gp <= 1e-9:
                break
            step = g / gp
            s -= step
            if -1e-5 < step < 1e-5:  # 0.01 mm
                break
        if s < s0:
            s = s0
        x, y, _, _ = path.evaluate(s)
        return x, y
