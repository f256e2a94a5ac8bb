r"""LQR on the dynamic lateral-error model, with curvature feed-forward.

Reference point: the CG. State ``x = [e1, ė1, e2, ė2]``: ``e1`` the CG's
cross-track error (positive left), ``e2 = ψ − ψ_path`` the heading error.
Model (Rajamani, *Vehicle Dynamics and Control*, 2nd ed., eq. 2.45; Snider 2009,
eq. 4.6), written with the **per-axle** cornering stiffness ``cf, cr`` of
:class:`~pathbench.model.vehicle.params.VehicleParams` (Rajamani's ``2 C_αf = cf``), at
forward speed ``v``::

    ẋ = A x + B δ + B_r ψ̇_des,   ψ̇_des = v κ

        ⎡0        1                 0              0                 ⎤
    A = ⎢0   −(cf+cr)/(m v)     (cf+cr)/m     (cr lr − cf lf)/(m v)  ⎥
        ⎢0        0                 0              1                 ⎥
        ⎣0  (cr lr − cf lf)/(Iz v) (cf lf − cr lr)/Iz  −(cf lf² + cr lr²)/(Iz v)⎦

    B = [0, cf/m, 0, cf lf/Iz]ᵀ

The paper prints ``lf cf / m`` in the last row of ``B``: it is ``lf cf / Iz``.

``(A, B)`` is discretised with a zero-order hold at the control period (the
matrix exponential of ``[[A, B], [0, 0]] Δt``) and the discrete algebraic Riccati
equation solved for ``Q = diag(q1..q4)``, ``R = r``
(``scipy.linalg.solve_discrete_are``); ``K = (R + BᵀPB)⁻¹ BᵀPA`` and ``δ_fb = −K x``.
The gain depends on speed, so it is scheduled: recomputed for each 0.25 m/s band
of forward speed (and cached), never reused across bands; below 1 m/s the 1 m/s
gain is used (the model is singular at v = 0).

Feed-forward for constant curvature κ (Rajamani eq. 3.12; the same form as
Apollo's lateral controller)::

    δ_ff = L κ + K_us v² κ + k3 e2_ss,   e2_ss = −lr κ + lf m v² κ / (cr L)

where ``e2_ss`` is the steady-state heading error (minus the body sideslip) on
the curve; with ``δ = −K x + δ_ff`` this makes the steady-state ``e1`` of the
linear model zero. (The issue text and Apollo write ``− k3 (lr κ − lf m v² κ/(cr L))``,
the same thing; printed versions with ``− k3 e2_ss`` have the sign of ``e2`` the
other way round.) ``feedforward:
false`` leaves it out, reproducing the paper's observation that a steady-state
error then remains on curves. Because the steering reaches the wheels only after
the actuator's lag and delay, the feed-forward curvature is read ``preview_s``
ahead along the path (default: ``steer_tau + steer_delay`` of the vehicle, 0.14 s
on the e2o); on constant curvature this changes nothing.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from pathbench.control.trackers.base import TRACKERS, LawTracker
from pathbench.core.config import ParamError, require
from pathbench.model.path_kernels import evaluate, project, wrap
from pathbench.model.vehicle.params import VehicleParams

SPEED_BAND = 0.25  #: width of the speed bands of the gain schedule [m/s]
V_MIN = 1.0  #: lowest design speed [m/s]
_HEAD = 7  #: tp's figures before the gain table (see lqr_law)


def lqr_law(tp: np.ndarray, ts: np.ndarray, pk: tuple, ob: np.ndarray) -> float:
    """The law (:data:`~.base.LAW_SIGNATURE`). ``tp = [feedforward, preview [s], understeer
    gradient, ss_k, lr, wheelbase, bands, then (k1, k2, k3, k4) per speed band]``, NaN for
    a band not designed yet: the law then asks for it (``ts[1] = 1``, ``ts[2]`` the band)."""
    segs, s0, meta, gs, gx, gy, _ = pk
    x, y, yaw, vx, vy, r = ob[0], ob[1], ob[2], ob[3], ob[4], ob[5]
    s, e1, heading, kappa, _, _ = project(segs, s0, meta, gs, gx, gy, x, y, ts[0], True)
    ts[0] = s
    v = vx if vx > 0.0 else 0.0
    e2 = wrap(yaw - heading)
    de1 = vy * math.cos(e2) + v * math.sin(e2)
    de2 = r - v * kappa
    band = int((V_MIN if v < V_MIN else v) / SPEED_BAND + 0.5)
    i = _HEAD + 4 * band
    if band >= tp[6] or tp[i] != tp[i]:
        ts[1] = 1.0
        ts[2] = band
        return math.nan
    k1, k2, k3, k4 = tp[i], tp[i + 1], tp[i + 2], tp[i + 3]
    delta = -(k1 * e1 + k2 * de1 + k3 * e2 + k4 * de2)
    if tp[0] != 0.0:
        if tp[1] > 0.0:
            kappa = evaluate(segs, s0, meta, s + v * tp[1])[3]
        e2_ss = -tp[4] * kappa + tp[3] * v * v * kappa
        delta += tp[5] * kappa + tp[2] * v * v * kappa + k3 * e2_ss
    return delta


def error_model(vehicle: VehicleParams, v: float) -> tuple[np.ndarray, np.ndarray]:
    """Continuous ``(A, B)`` of the lateral-error model at speed ``v`` [m/s]."""
    m, iz, lf, lr, cf, cr = vehicle.mass, vehicle.iz, vehicle.lf, vehicle.lr, vehicle.cf, vehicle.cr
    a = np.array(
        [
            [0.0, 1.0, 0.0, 0.0],
            [0.0, -(cf + cr) / (m * v), (cf + cr) / m, (cr * lr - cf * lf) / (m * v)],
            [0.0, 0.0, 0.0, 1.0],
            [0.0, (cr * lr - cf * lf) / (iz * v), (cf * lf - cr * lr) / iz,
             -(cf * lf * lf + cr * lr * lr) / (iz * v)],
        ]
    )  # fmt: skip
    b = np.array([[0.0], [cf / m], [0.0], [cf * lf / iz]])
    return a, b


def path_rate_input(vehicle: VehicleParams, v: float) -> np.ndarray:
    """Rajamani's ``B₂`` (eq. 2.45): the column (4,) through which the path's yaw rate
    ``ψ̇_des = v κ`` [rad/s] enters the error model at speed ``v`` [m/s]."""
    m, iz, lf, lr, cf, cr = vehicle.mass, vehicle.iz, vehicle.lf, vehicle.lr, vehicle.cf, vehicle.cr
    return np.array(
        [0.0, (cr * lr - cf * lf) / (m * v) - v, 0.0, -(cf * lf**2 + cr * lr**2) / (iz * v)]
    )


def discrete_gain(
    vehicle: VehicleParams, v: float, dt: float, q: np.ndarray, r: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(K, Ad, Bd)``: discrete LQR gain (1×4) and the ZOH model at speed ``v``."""
    from scipy.linalg import expm, solve_discrete_are  # deferred: a slow import

    a, b = error_model(vehicle, v)
    # zero-order hold: expm([[A, B], [0, 0]] dt) = [[Ad, Bd], [0, I]]
    m = np.zeros((5, 5))
    m[:4, :4], m[:4, 4:] = a * dt, b * dt
    em = expm(m)
    ad, bd = em[:4, :4], em[:4, 4:]
    p = solve_discrete_are(ad, bd, q, np.array([[r]]))
    k = np.linalg.solve(np.array([[r]]) + bd.T @ p @ bd, bd.T @ p @ ad)
    return k, ad, bd


@TRACKERS.register("lqr")
class LQR(LawTracker):
    """Discrete LQR on the dynamic error model, speed-scheduled, with feed-forward."""

    law = staticmethod(lqr_law)
    law_state = 3
    requests = True

    @dataclass(frozen=True)
    class Params:
        q1: float = field(
            default=1.0,
            metadata={"doc": "weight on e1", "unit": "1/m^2", "tune": (0.1, 10.0, "log")},
        )
        q2: float = field(default=0.0, metadata={"doc": "weight on de1/dt", "unit": "s^2/m^2"})
        q3: float = field(
            default=0.0,
            metadata={"doc": "weight on e2", "unit": "1/rad^2", "tune": (0.001, 10.0, "log")},
        )
        q4: float = field(default=0.0, metadata={"doc": "weight on de2/dt", "unit": "s^2/rad^2"})
        r: float = field(default=10.0, metadata={"doc": "weight on steering", "unit": "1/rad^2"})
        feedforward: bool = field(
            default=True, metadata={"doc": "curvature feed-forward", "unit": ""}
        )
        preview_s: float = field(
            default=-1.0,
            metadata={"doc": "feed-forward curvature taken this far ahead; "
                             "-1 = the steering lag plus delay of the vehicle", "unit": "s"},
        )  # fmt: skip

        def __post_init__(self) -> None:
            require(self, positive=("r",), non_negative=("q1", "q2", "q3", "q4"))
            if self.preview_s < 0 and self.preview_s != -1.0:
                raise ParamError("preview_s", f"must be >= 0 or -1, got {self.preview_s}")
            if not self.q1 > 0:
                raise ParamError(
                    "q1", f"must be > 0 (the cross-track error must be weighted), got {self.q1}"
                )

    def __init__(self, params: object, vehicle: VehicleParams, dt: float = 0.02) -> None:
        self._q: np.ndarray | None = None
        super().__init__(params, vehicle, dt)
        p = self.params
        self._q = np.diag([p.q1, p.q2, p.q3, p.q4])

    def law_params(self) -> np.ndarray:
        veh = self.vehicle
        pre = self.params.preview_s
        preview = veh.steer_tau + veh.steer_delay if pre == -1.0 else pre
        ss_k = veh.lf * veh.mass / (veh.cr * veh.wheelbase)
        bands = 64  # 16 m/s; more on demand
        head = [
            float(self.params.feedforward),
            preview,
            veh.understeer_gradient,
            ss_k,
            veh.lr,
            veh.wheelbase,
            bands,
        ]
        return np.concatenate([head, np.full(4 * bands, np.nan)])

    def _design(self, band: int) -> None:
        """Put the discrete LQR gain of speed band ``band`` into the table (growing it)."""
        if band >= self.tp[6]:
            bands = max(2 * int(self.tp[6]), band + 1)
            grown = np.full(_HEAD + 4 * bands, np.nan)
            grown[: self.tp.size] = self.tp
            grown[6] = bands
            self.tp = grown
        assert self._q is not None
        kk, _, _ = discrete_gain(
            self.vehicle, max(band * SPEED_BAND, V_MIN), self.dt, self._q, self.params.r
        )
        self.tp[_HEAD + 4 * band : _HEAD + 4 * band + 4] = kk[0, :4]

    def serve(self, asked: np.ndarray) -> None:
        self._design(int(asked[2]))

    def gain(self, v: float) -> tuple[float, float, float, float]:
        """Scheduled gain ``(k1, k2, k3, k4)`` for forward speed ``v`` [m/s]."""
        band = int(max(v, V_MIN) / SPEED_BAND + 0.5)
        i = _HEAD + 4 * band
        if band >= self.tp[6] or self.tp[i] != self.tp[i]:
            self._design(band)
        k = self.tp[i : i + 4]
        return (float(k[0]), float(k[1]), float(k[2]), float(k[3]))
