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

from pathbench.control.trackers.base import TRACKERS, Observation, Tracker
from pathbench.core.config import require
from pathbench.model.path import Path, wrap_angle


@TRACKERS.register("stanley")
class Stanley(Tracker):
    """Stanley front-axle tracker."""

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

    def steer(self, obs: Observation, path: Path) -> float:
        p = self.params
        lf = self.vehicle.lf
        xf = obs.x + lf * math.cos(obs.yaw)
        yf = obs.y + lf * math.sin(obs.yaw)
        ref = self.project(xf, yf, path)
        v = max(obs.vx, 0.0)
        theta_e = wrap_angle(ref.heading - obs.yaw)
        delta = theta_e + math.atan2(-p.k * ref.cte, p.k_soft + v)
        if p.k_yaw:
            delta += p.k_yaw * (v * ref.curvature - obs.yaw_rate)
        return delta
