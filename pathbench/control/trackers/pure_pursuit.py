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

import numpy as np

from pathbench.control.trackers.base import TRACKERS, LawTracker
from pathbench.core.config import require
from pathbench.model.path import Path
from pathbench.model.path_kernels import evaluate, project


def goal_point(
    segs: np.ndarray,
    s0: np.ndarray,
    meta: np.ndarray,
    px: float,
    py: float,
    s_ref: float,
    cte: float,
    ld: float,
) -> tuple[float, float]:
    """Path point ahead of ``s_ref`` at distance ``ld`` from ``(px, py)`` (Newton on s)."""
    if abs(cte) >= ld:
        x, y, th, _ = evaluate(segs, s0, meta, s_ref)
        return x - 0.0 * math.sin(th), y + 0.0 * math.cos(th)  # Path.position(s_ref)
    s = s_ref + math.sqrt(ld * ld - cte * cte)
    ld2 = ld * ld
    for _ in range(5):
        x, y, th, _ = evaluate(segs, s0, meta, s)
        dx, dy = x - px, y - py
        g = dx * dx + dy * dy - ld2
        gp = 2.0 * (dx * math.cos(th) + dy * math.sin(th))
        if gp <= 1e-9:
            break
        step = g / gp
        s -= step
        if -1e-5 < step < 1e-5:  # 0.01 mm
            break
    if s < s_ref:
        s = s_ref
    x, y, _, _ = evaluate(segs, s0, meta, s)
    return x, y


_GOAL_SIG = (
    "UniTuple(float64, 2)(float64[:, ::1], float64[::1], float64[::1], float64, float64, "
    "float64, float64, float64)"
)


def pure_pursuit_law(tp: np.ndarray, ts: np.ndarray, pk: tuple, ob: np.ndarray) -> float:
    """The law (``tp = [k, d, lr, wheelbase]``; :data:`~.base.LAW_SIGNATURE`)."""
    segs, s0, meta, gs, gx, gy, _ = pk
    x, y, yaw, vx = ob[0], ob[1], ob[2], ob[3]
    k, d, lr, wb = tp[0], tp[1], tp[2], tp[3]
    c, s = math.cos(yaw), math.sin(yaw)
    xr, yr = x - lr * c, y - lr * s
    ps, cte, _, _, _, _ = project(segs, s0, meta, gs, gx, gy, xr, yr, ts[0], True)
    ts[0] = ps
    ld = k * (0.0 if vx < 0.0 else vx) + d
    gx_, gy_ = goal_point(segs, s0, meta, xr, yr, ps, cte, ld)
    alpha = math.atan2(gy_ - yr, gx_ - xr) - yaw
    return math.atan2(2.0 * wb * math.sin(alpha), ld)


@TRACKERS.register("pure_pursuit")
class PurePursuit(LawTracker):
    """Pure pursuit with speed-proportional look-ahead, from the rear axle."""

    law = staticmethod(pure_pursuit_law)
    law_helpers = ((goal_point, _GOAL_SIG),)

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

    def law_params(self) -> np.ndarray:
        p = self.params
        return np.array([p.k, p.d, self.vehicle.lr, self.vehicle.wheelbase])

    @staticmethod
    def goal_point(
        path: Path, px: float, py: float, s0: float, cte: float, ld: float
    ) -> tuple[float, float]:
        """Path point ahead of ``s0`` at distance ``ld`` from ``(px, py)`` (Newton on s)."""
        return goal_point(path._seg, path._s0, path._meta_t, px, py, s0, cte, ld)
