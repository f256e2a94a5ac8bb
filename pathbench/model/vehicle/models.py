"""Bicycle-model right-hand sides and their RK4 integration.

State (all at the centre of gravity, SI units): ``x, y`` position [m], ``yaw``
[rad], body-frame velocities ``vx, vy`` [m/s] and yaw rate ``r`` [rad/s].
Inputs over a step: road-wheel steering angle ``delta`` [rad] (varying linearly
over the step at rate ``ddelta`` [rad/s], as the actuator model delivers it) and
the signed powertrain force ``fx`` [N] (drive > 0, brake < 0).

Dynamic bicycle (Rajamani, *Vehicle Dynamics and Control*, 2nd ed., §2.3, with
the nonlinear kinematic terms kept)::

    m (v̇x − vy r) = Fx − Fyf sin δ
    m (v̇y + vx r) = Fyf cos δ + Fyr
    Iz ṙ          = lf Fyf cos δ − lr Fyr
    αf = δ − atan2(vy + lf r, vx),    αr = −atan2(vy − lr r, vx)

Tyres: ``linear`` ``Fy = C α``; ``fiala`` (Pacejka, *Tire and Vehicle Dynamics*,
brush model with parabolic pressure; as used by Hindiyeh & Gerdes 2014)::

    z = tan α,  z_sl = 3 μ Fz / C
    Fy = C z − C² |z| z / (3 μ Fz) + C³ z³ / (27 μ² Fz²)   for |z| < z_sl
    Fy = μ Fz sign(z)                                       otherwise

with the static axle loads ``Fz``; it equals the linear tyre to first order and
never exceeds ``μ Fz``.

Kinematic bicycle (Rajamani §2.2), written in the same states: ``r = vx tan δ / L``
and ``vy = vx lr tan δ / L``; their time derivatives follow from ``δ̇`` and
``v̇x = Fx/m`` (as in Kabzan et al., "AMZ Driverless", JFR 2019), plus a relaxation
(time constant ``KIN_TAU``) that pulls ``vy, r`` onto the kinematic manifold if
they start off it.

Below ``BLEND_V_LO`` the ``dynamic`` model is purely kinematic, above
``BLEND_V_HI`` purely dynamic, and in between the two right-hand sides are mixed
linearly in ``vx``; so starting from rest is never singular.

External forces (``set_external``) add to the longitudinal and lateral force
balances: ``m (v̇x − vy r) = … + F_ext,x`` and ``m (v̇y + vx r) = … + F_ext,y``.

Longitudinal resistances: rolling ``c_rr m g`` and drag ``drag_coeff vx²``; braking
and rolling resistance fade out linearly below ``STOP_V`` so the car stops and
never reverses.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from functools import partial
from typing import Any, Literal

import numpy as np

from pathbench.core.jit import kernels
from pathbench.model.vehicle.params import G, VehicleParams

BLEND_V_LO = 1.0  #: below this forward speed [m/s] the model is kinematic
BLEND_V_HI = 2.5  #: above this forward speed [m/s] the model is fully dynamic
KIN_TAU = 0.05  #: relaxation time constant of the kinematic manifold [s]
STOP_V = 0.1  #: speed [m/s] below which brake and rolling resistance fade out

ModelName = Literal["dynamic", "kinematic"]

Deriv = Callable[..., tuple[float, float, float, float, float, float]]
Stepper = Callable[..., tuple[float, float, float, float, float, float]]

_INV_STOP = 1.0 / STOP_V
_INV_BLEND = 1.0 / (BLEND_V_HI - BLEND_V_LO)
_INV_KT = 1.0 / KIN_TAU
# positions in a model's constants vector (the last two are the external forces, written by
# set_external); flags are 1.0 or 0.0
(_INV_M, _INV_IZ, _LF, _LR, _INV_L, _CF, _CR, _LINEAR, _FMAX_F, _FMAX_R, _ZSL_F, _ZSL_R,
 _KF2, _KF3, _KR2, _KR3, _ROLL, _DRAG, _DYNAMIC, _HOLD,
 _EXT_LONG, _EXT_LAT) = range(22)  # fmt: skip


class BicycleModel:
    """A kinematic or dynamic bicycle model with an RK4 stepper.

    The right-hand side and the stepper are compiled to machine code
    (:mod:`pathbench.core.jit`; ``PATHBENCH_JIT=0`` keeps them Python, with the same results).

    Parameters
    ----------
    params
        The vehicle.
    kind
        ``"dynamic"`` (tyre forces, blended to kinematic at low speed) or
        ``"kinematic"`` (no tyre slip at any speed).
    hold_speed
        An ideal longitudinal loop: ``v̇x = 0`` whatever the forces (for open-loop
        manoeuvres at constant speed, e.g. a step steer).

    Attributes
    ----------
    deriv : callable
        ``deriv(x, y, yaw, vx, vy, r, delta, ddelta, fx)`` → state derivative
        ``(ẋ, ẏ, ψ̇, v̇x, v̇y, ṙ)``.
    step : callable
        ``step(x, y, yaw, vx, vy, r, delta, ddelta, fx, dt)`` → state after one RK4
        step of ``dt`` seconds with ``δ(t) = delta + ddelta t``.
    lateral_accel : callable
        ``lateral_accel(vx, vy, r, delta, ddelta, fx)`` → body-frame lateral acceleration
        at the CG, ``v̇y + vx r`` [m/s²].
    """

    def __init__(
        self, params: VehicleParams, kind: ModelName = "dynamic", *, hold_speed: bool = False
    ) -> None:
        if kind not in ("dynamic", "kinematic"):
            raise ValueError(f"unknown model {kind!r} (dynamic, kinematic)")
        self.params = params
        self.kind = kind
        _, deriv, lat, step = compiled()
        consts = _constants(params, kind, hold_speed)
        # the compiled functions take a float64 array; Python indexes a list faster
        self._p: Any = consts if step is _step else np.array(consts, dtype=float)
        self.deriv: Deriv = partial(deriv, self._p)
        self.step: Stepper = partial(step, self._p)
        self.lateral_accel: Callable[..., float] = partial(lat, self._p)

    def set_external(self, f_long: float, f_lat: float) -> None:
        """External forces [N] at the CG held from now on (road disturbances: bumps along
        the body x axis, bank and wind along y; they act in the dynamic right-hand side,
        not in the kinematic one used at walking speed)."""
        self._p[_EXT_LONG] = f_long
        self._p[_EXT_LAT] = f_lat


def compiled() -> tuple[Callable[..., Any], ...]:
    """The model's functions ``(rhs, deriv, lateral_accel, step)``, compiled in this process
    on first use (:func:`pathbench.core.jit.kernels`); each takes the constants vector first."""
    return kernels(
        (_rhs, _sig(8, _STATE)),
        (_deriv, _sig(10, _STATE)),
        (_lat_accel, _sig(7, "float64")),
        (_step, _sig(11, _STATE)),
    )


_STATE = "UniTuple(float64, 6)"


def _sig(n_args: int, returns: str) -> str:
    """numba signature: the constants vector, then ``n_args − 1`` floats."""
    return f"{returns}(float64[::1], {', '.join(['float64'] * (n_args - 1))})"


def fiala_force(alpha: float, c: float, fz: float, mu: float) -> float:
    """Fiala brush-model lateral force [N] for slip angle ``alpha`` [rad].

    Parameters
    ----------
    alpha
        Slip angle [rad].
    c
        Cornering stiffness [N/rad] (per axle if ``fz`` is the axle load).
    fz
        Vertical load [N].
    mu
        Friction coefficient.
    """
    fmax = mu * fz
    z = math.tan(alpha)
    if abs(z) >= 3.0 * fmax / c:
        return math.copysign(fmax, z)
    return c * z - c * c * abs(z) * z / (3.0 * fmax) + c**3 * z**3 / (27.0 * fmax * fmax)


def _constants(p: VehicleParams, kind: str, hold_speed: bool) -> list[float]:
    """The constants vector of a model, in the order of the ``_INV_M …`` positions."""
    m = p.mass
    fmax_f = p.mu * p.fz_front
    fmax_r = p.mu * p.fz_rear
    cf, cr = p.cf, p.cr
    return [
        1.0 / m, 1.0 / p.iz, p.lf, p.lr, 1.0 / (p.lf + p.lr), cf, cr,
        float(p.tire == "linear"), fmax_f, fmax_r, 3.0 * fmax_f / cf, 3.0 * fmax_r / cr,
        cf * cf / (3.0 * fmax_f), cf**3 / (27.0 * fmax_f * fmax_f),
        cr * cr / (3.0 * fmax_r), cr**3 / (27.0 * fmax_r * fmax_r),
        p.c_rr * m * G, p.drag_coeff, float(kind == "dynamic"), float(hold_speed), 0.0, 0.0,
    ]  # fmt: skip


# The functions below are compiled by pathbench.core.jit: floats, tuples and indexing of the
# constants vector only. _rhs is long on purpose: it is unrolled scalar math, run four
# times per RK4 step.
def _rhs(
    p: Any, yaw: float, vx: float, vy: float, r: float, delta: float, ddelta: float, fx: float
) -> tuple[float, float, float, float, float, float]:
    """State derivative ``(ẋ, ẏ, ψ̇, v̇x, v̇y, ṙ)`` (the position does not enter it)."""
    c = math.cos(yaw)
    s = math.sin(yaw)
    dx = vx * c - vy * s
    dy = vx * s + vy * c
    # longitudinal force: brake and rolling resistance fade out near standstill
    fade = vx * _INV_STOP if vx < STOP_V else 1.0
    roll = p[_ROLL]
    drag = p[_DRAG]
    if fx >= 0.0:
        f_long = fx - roll * fade - drag * vx * abs(vx) + p[_EXT_LONG]
    else:
        f_long = fx * fade - roll * fade - drag * vx * abs(vx) + p[_EXT_LONG]
    inv_m = p[_INV_M]
    lf = p[_LF]
    lr = p[_LR]
    w = (vx - BLEND_V_LO) * _INV_BLEND if p[_DYNAMIC] != 0.0 else 0.0
    dvx_k = dvy_k = dr_k = 0.0
    if w < 1.0:
        # kinematic right-hand side
        inv_l = p[_INV_L]
        t = math.tan(delta)
        ax = f_long * inv_m
        dkin = (ax * t + vx * ddelta * (1.0 + t * t)) * inv_l
        dvx_k = ax
        dvy_k = lr * dkin + (vx * lr * t * inv_l - vy) * _INV_KT
        dr_k = dkin + (vx * t * inv_l - r) * _INV_KT
    if w <= 0.0:
        dvx, dvy, dr = dvx_k, dvy_k, dr_k
    else:
        af = delta - math.atan2(vy + lf * r, vx)
        ar = -math.atan2(vy - lr * r, vx)
        if p[_LINEAR] != 0.0:
            fyf = p[_CF] * af
            fyr = p[_CR] * ar
        else:
            z = math.tan(af)
            if abs(z) >= p[_ZSL_F]:
                fyf = math.copysign(p[_FMAX_F], z)
            else:
                fyf = p[_CF] * z - p[_KF2] * abs(z) * z + p[_KF3] * z * z * z
            z = math.tan(ar)
            if abs(z) >= p[_ZSL_R]:
                fyr = math.copysign(p[_FMAX_R], z)
            else:
                fyr = p[_CR] * z - p[_KR2] * abs(z) * z + p[_KR3] * z * z * z
        fyf_c = fyf * math.cos(delta)
        dvx = r * vy + (f_long - fyf * math.sin(delta)) * inv_m
        dvy = -r * vx + (fyf_c + fyr + p[_EXT_LAT]) * inv_m
        dr = (lf * fyf_c - lr * fyr) * p[_INV_IZ]
        if w < 1.0:
            k = 1.0 - w
            dvx = w * dvx + k * dvx_k
            dvy = w * dvy + k * dvy_k
            dr = w * dr + k * dr_k
    if p[_HOLD] != 0.0:
        dvx = 0.0
    return dx, dy, r, dvx, dvy, dr


def _deriv(
    p: Any,
    x: float,
    y: float,
    yaw: float,
    vx: float,
    vy: float,
    r: float,
    delta: float,
    ddelta: float,
    fx: float,
) -> tuple[float, float, float, float, float, float]:
    return _rhs(p, yaw, vx, vy, r, delta, ddelta, fx)


def _lat_accel(
    p: Any, vx: float, vy: float, r: float, delta: float, ddelta: float, fx: float
) -> float:
    return _rhs(p, 0.0, vx, vy, r, delta, ddelta, fx)[4] + vx * r


def _step(
    p: Any,
    x: float,
    y: float,
    yaw: float,
    vx: float,
    vy: float,
    r: float,
    delta: float,
    ddelta: float,
    fx: float,
    dt: float,
) -> tuple[float, float, float, float, float, float]:
    h = 0.5 * dt
    dm = delta + ddelta * h
    k1 = _rhs(p, yaw, vx, vy, r, delta, ddelta, fx)
    k2 = _rhs(p, yaw + h * k1[2], vx + h * k1[3], vy + h * k1[4], r + h * k1[5], dm, ddelta, fx)
    k3 = _rhs(p, yaw + h * k2[2], vx + h * k2[3], vy + h * k2[4], r + h * k2[5], dm, ddelta, fx)
    k4 = _rhs(
        p,
        yaw + dt * k3[2],
        vx + dt * k3[3],
        vy + dt * k3[4],
        r + dt * k3[5],
        delta + ddelta * dt,
        ddelta,
        fx,
    )
    d6 = dt / 6.0
    vx_n = vx + d6 * (k1[3] + 2.0 * (k2[3] + k3[3]) + k4[3])
    return (
        x + d6 * (k1[0] + 2.0 * (k2[0] + k3[0]) + k4[0]),
        y + d6 * (k1[1] + 2.0 * (k2[1] + k3[1]) + k4[1]),
        yaw + d6 * (k1[2] + 2.0 * (k2[2] + k3[2]) + k4[2]),
        vx_n if vx_n > 0.0 else 0.0,
        vy + d6 * (k1[4] + 2.0 * (k2[4] + k3[4]) + k4[4]),
        r + d6 * (k1[5] + 2.0 * (k2[5] + k3[5]) + k4[5]),
    )
