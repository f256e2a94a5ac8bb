"""A plugin tracker: pure pursuit with understeer feed-forward (reference point: rear axle).

Pure pursuit (Coulter 1992) steers the rear axle on the arc through a goal point on the path
at the look-ahead distance ``L_d = k v + d``; its geometry knows the kinematic steer ``L/R``
of an arc but not the extra steer an understeering car needs there. A steady turn of radius
``R`` at lateral acceleration ``a_y = v²/R`` takes

    δ = L/R + K_us a_y

(Rajamani, *Vehicle Dynamics and Control*, eq. 3.15; ``K_us`` the understeer gradient,
``VehicleParams.understeer_gradient``), so this law adds the second term, from the path's
curvature ``κ`` at the rear axle's projection:

    δ = atan(2 L sin α / L_d) + k_ff K_us v² κ

**What it changes.** Near the path, pure pursuit answers a cross-track error ``e`` of the rear
axle with ``δ ≈ −2 L e / L_d²``, so in a steady turn the feed-forward moves the car toward
the centre by

    Δe = k_ff K_us v² κ L_d² / (2 L)

— on the e2o at 20 km/h on the 20 m circle, 15 mm of pure pursuit's 62 mm outside the path
(``test_pure_pursuit_ff.py`` checks Δe at 10, 20 and 30 km/h). The rest of pure pursuit's
offset it leaves: the CG sits ahead of the rear axle (``l_r²/2R`` outside) and the rear
tyres' slip angle turns the heading into the turn. With ``k_ff = 0`` the law is the built-in
``pure_pursuit``, step for step.

Use it from a campaign in this folder: ``plugins: [pure_pursuit_ff.py]``, then
``trackers: {pure_pursuit_ff: {k_ff: [0.0, 1.0]}}``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from pathbench.control.observation import Observation
from pathbench.control.trackers.base import TRACKERS, Tracker
from pathbench.control.trackers.pure_pursuit import PurePursuit
from pathbench.core.config import require
from pathbench.model.path import Path


@TRACKERS.register("pure_pursuit_ff")
class PurePursuitFF(Tracker):
    """Pure pursuit plus the understeer feed-forward K_us v² κ, from the rear axle."""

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
        k_ff: float = field(
            default=1.0,
            metadata={"doc": "share of the understeer feed-forward K_us v² κ", "unit": "-",
                      "tune": (0.0, 2.0)},
        )  # fmt: skip

        def __post_init__(self) -> None:
            require(self, positive=("d",), non_negative=("k", "k_ff"))

    def steer(self, obs: Observation, path: Path) -> float:
        """Road-wheel angle command [rad]: pure pursuit's plus the feed-forward."""
        p, car = self.params, self.vehicle
        xr = obs.x - car.lr * math.cos(obs.yaw)  # the rear axle's centre
        yr = obs.y - car.lr * math.sin(obs.yaw)
        ref = self.project(xr, yr, path)
        v = max(obs.vx, 0.0)
        ld = p.k * v + p.d
        gx, gy = PurePursuit.goal_point(path, xr, yr, ref.s, ref.cte, ld)
        alpha = math.atan2(gy - yr, gx - xr) - obs.yaw
        feedback = math.atan2(2.0 * car.wheelbase * math.sin(alpha), ld)
        return feedback + p.k_ff * car.understeer_gradient * v * v * ref.curvature
