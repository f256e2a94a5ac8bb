r"""Rear-wheel feedback (Samson's kinematic path-following law), reference point: rear axle.

Beyond the paper. With ``e`` the rear axle's cross-track error (positive left),
``θ_e = ψ − ψ_path`` the heading error and ``κ`` the path curvature at the rear axle's
projection, the kinematic model in path coordinates is (Samson 1992; Paden et al.,
*IEEE T-IV* 2016, §V-B)::

    ė   = v sin θ_e
    θ̇_e = ω − v κ cos θ_e / (1 − κ e),     ω = v tan δ / L   (the yaw rate)

and the law::

    ω = v κ cos θ_e / (1 − κ e) − k_θ |v| θ_e − k_e v (sin θ_e / θ_e) e
    δ = atan(L ω / v)

With ``V = e² + θ_e² / k_e``, ``V̇ = −2 k_θ |v| θ_e² / k_e ≤ 0``: the kinematic closed
loop converges from any heading error below π (LaSalle). Linearised, in distance ``s``
along the path, ``e'' + k_θ e' + k_e e = 0``: natural frequency ``√k_e`` [rad/m], damping
ratio ``k_θ / (2 √k_e)``, the same at every speed — so in time the loop is ``v`` times
faster at speed ``v`` and meets the steering actuator's lag there. ``ω / v`` is formed
without dividing by ``v`` (the law is well defined at standstill), ``sin θ_e / θ_e`` by
its series near 0, and ``1 − κ e`` is kept ≥ 0.1 (beyond the centre of curvature the
model has no meaning). The form is that of the widely used PythonRobotics demo
(``rear_wheel_feedback``, gains ``KTH = 1.0``, ``KE = 0.5``).

Defaults ``k_e = 0.1`` [1/m²] and ``k_theta = 0.63`` [1/m] (damping ratio 1.0, 0.32 rad/m):
the largest critically damped pair that finishes all twelve course/speed cells of the
paper's grid on the e2o (and 0.5 m off the straight). With the demo's gains (0.5, 1.0) or
(0.3, 1.1) the runs diverge at 20 and 35 km/h: 0.5 m off, the first command saturates the
0.5 rad/s steering rate and the loop, fast in time at speed, oscillates. Tuning ranges are a factor
10 either side of the defaults, as for every tracker.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from pathbench.control.trackers.base import TRACKERS, LawTracker
from pathbench.core.config import require
from pathbench.model.path_kernels import project, wrap


def rear_wheel_feedback_law(tp: np.ndarray, ts: np.ndarray, pk: tuple, ob: np.ndarray) -> float:
    """The law (``tp = [k_e, k_theta, lr, wheelbase]``; :data:`~.base.LAW_SIGNATURE`)."""
    segs, s0, meta, gs, gx, gy, _ = pk
    x, y, yaw, vx = ob[0], ob[1], ob[2], ob[3]
    k_e, k_theta, lr, wb = tp[0], tp[1], tp[2], tp[3]
    cy, sy = math.cos(yaw), math.sin(yaw)
    s, e, heading, k, _, _ = project(
        segs, s0, meta, gs, gx, gy, x - lr * cy, y - lr * sy, ts[0], True
    )
    ts[0] = s
    th = wrap(yaw - heading)
    sinc = 1.0 - th * th / 6.0 if abs(th) < 1e-4 else math.sin(th) / th
    den = 1.0 - k * e
    den = 0.1 if den < 0.1 else den  # max(1 − κe, 0.1), as Python's max
    sign = 1.0 if vx >= 0.0 else -1.0
    # ω / v, so that δ = atan(L ω / v) needs no division by v
    w_over_v = k * math.cos(th) / den - k_theta * sign * th - k_e * sinc * e
    return math.atan(wb * w_over_v)


@TRACKERS.register("rear_wheel_feedback")
class RearWheelFeedback(LawTracker):
    """Samson's rear-wheel feedback law on the rear axle."""

    law = staticmethod(rear_wheel_feedback_law)

    @dataclass(frozen=True)
    class Params:
        k_e: float = field(
            default=0.1,
            metadata={"doc": "cross-track gain", "unit": "1/m^2", "tune": (0.01, 1.0, "log")},
        )
        k_theta: float = field(
            default=0.63,
            metadata={"doc": "heading-error gain", "unit": "1/m", "tune": (0.063, 6.3, "log")},
        )

        def __post_init__(self) -> None:
            require(self, non_negative=("k_e", "k_theta"))

    def law_params(self) -> np.ndarray:
        p = self.params
        return np.array([p.k_e, p.k_theta, self.vehicle.lr, self.vehicle.wheelbase])
