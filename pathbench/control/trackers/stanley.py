"""Stanley (Hoffmann et al. 2007), reference point: front-axle centre.

::

    δ = θ_e + atan(k e_f / (k_soft + v)) + k_yaw (r_ref − r)

with ``θ_e = θ_path − ψ`` the heading error and ``e_f`` the cross-track error of
the front axle, positive to the **right** of the path in Hoffmann's convention;
pathbench's cross-track error is positive left, so ``e_f = −cte``. ``k_soft``
keeps the gain finite at low speed. The optional yaw-rate damping term
(Hoffmann et al., ACC 2007, eq. 6) uses ``r_ref = v κ``; ``k_yaw = 0`` gives the
classic law the paper uses.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from pathbench.control.trackers.base import TRACKERS, LawTracker
from pathbench.core.config import require
from pathbench.model.path_kernels import project, wrap


def stanley_law(tp: np.ndarray, ts: np.ndarray, pk: tuple, ob: np.ndarray) -> float:
    """The law (``tp = [k, k_soft, k_yaw, lf]``; :data:`~.base.LAW_SIGNATURE`)."""
    segs, s0, meta, gs, gx, gy, _ = pk
    x, y, yaw, vx, r = ob[0], ob[1], ob[2], ob[3], ob[5]
    k, k_soft, k_yaw, lf = tp[0], tp[1], tp[2], tp[3]
    xf = x + lf * math.cos(yaw)
    yf = y + lf * math.sin(yaw)
    s, cte, heading, kappa, _, _ = project(segs, s0, meta, gs, gx, gy, xf, yf, ts[0], True)
    ts[0] = s
    v = 0.0 if vx < 0.0 else vx  # max(vx, 0.0), as Python's max treats NaN
    theta_e = wrap(heading - yaw)
    delta = theta_e + math.atan2(-k * cte, k_soft + v)
    if k_yaw != 0.0:
        delta += k_yaw * (v * kappa - r)
    return delta


@TRACKERS.register("stanley")
class Stanley(LawTracker):
    """Stanley front-axle tracker."""

    law = staticmethod(stanley_law)

    @dataclass(frozen=True)
    class Params:
        k: float = field(
            default=2.5,
            metadata={"doc": "cross-track gain", "unit": "1/s", "tune": (0.25, 25.0, "log")},
        )
        k_soft: float = field(default=1.0, metadata={"doc": "softening speed", "unit": "m/s"})
        k_yaw: float = field(
            default=0.0, metadata={"doc": "yaw-rate damping gain", "unit": "s", "tune": (0.0, 1.0)}
        )

        def __post_init__(self) -> None:
            require(self, positive=("k_soft",), non_negative=("k", "k_yaw"))

    def law_params(self) -> np.ndarray:
        p = self.params
        return np.array([p.k, p.k_soft, p.k_yaw, self.vehicle.lf])
