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
from typing import Literal

from pathbench.vehicle.params import G, VehicleParams

BLEND_V_LO = 1.0  #: below this forward speed [m/s] the model is kinematic
BLEND_V_HI = 2.5  #: above this forward speed [m/s] the model is fully dynamic
KIN_TAU = 0.05  #: relaxation time constant of the kinematic manifold [s]
STOP_V = 0.1  #: speed [m/s] below which brake and rolling resistance fade out

ModelName = Literal["dynamic", "kinematic"]

Deriv = Callable[..., tuple[float, float, float, float, float, float]]
Stepper = Callable[..., tuple[float, float, float, float, float, float]]


class BicycleModel:
    """A kinematic or dynamic bicycle model with an RK4 stepper.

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
    set_external : callable
        ``set_external(f_long, f_lat)``: external forces [N] at the CG held from now on
        (road disturbances: bumps along the body x axis, bank and wind along y; they act
        in the dynamic right-hand side, not in the kinematic one used at walking speed).
    """

    def __init__(
        self, params: VehicleParams, kind: ModelName = "dynamic", *, hold_speed: bool = False
    ) -> None:
        if kind not in ("dynamic", "kinematic"):
            raise ValueError(f"unknown model {kind!r} (dynamic, kinematic)")
        self.params = params
        self.kind = kind
        self.deriv = _make_deriv(params, kind)
        self.set_external: Callable[[float, float], None] = self.deriv.set_external  # type: ignore[attr-defined]
        if hold_speed:
            free = self.deriv

            def held(*args: float) -> tuple[float, float, float, float, float, float]:
                d = free(*args)
                return d[0], d[1], d[2], 0.0, d[4], d[5]

            self.deriv = held
        self.step = _make_step(self.deriv)

    def lateral_accel(
        self, vx: float, vy: float, r: float, delta: float, ddelta: float, fx: float
    ) -> float:
        """Body-frame lateral acceleration at the CG, ``v̇y + vx r`` [m/s²]."""
        d = self.deriv(0.0, 0.0, 0.0, vx, vy, r, delta, ddelta, fx)
        return d[4] + vx * r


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


# _make_deriv is long on purpose: the right-hand side is unrolled scalar math, written
# once per model variant, because it runs four times per RK4 step.
def _make_deriv(p: VehicleParams, kind: str) -> Deriv:
    m = p.mass
    inv_m = 1.0 / m
    inv_iz = 1.0 / p.iz
    lf, lr = p.lf, p.lr
    inv_l = 1.0 / (lf + lr)
    cf, cr = p.cf, p.cr
    linear = p.tire == "linear"
    fmax_f = p.mu * p.fz_front
    fmax_r = p.mu * p.fz_rear
    zsl_f = 3.0 * fmax_f / cf
    zsl_r = 3.0 * fmax_r / cr
    kf2 = cf * cf / (3.0 * fmax_f)
    kf3 = cf**3 / (27.0 * fmax_f * fmax_f)
    kr2 = cr * cr / (3.0 * fmax_r)
    kr3 = cr**3 / (27.0 * fmax_r * fmax_r)
    roll = p.c_rr * m * G
    drag = p.drag_coeff
    dynamic = kind == "dynamic"
    v_lo = BLEND_V_LO
    inv_blend = 1.0 / (BLEND_V_HI - BLEND_V_LO)
    inv_kt = 1.0 / KIN_TAU
    inv_stop = 1.0 / STOP_V
    cos, sin, tan, atan2, copysign = math.cos, math.sin, math.tan, math.atan2, math.copysign
    ext_long = 0.0  # external longitudinal force (road disturbance) [N]
    ext_lat = 0.0  # external lateral force at the CG (bank, wind) [N]

    def set_external(f_long: float, f_lat: float) -> None:
        nonlocal ext_long, ext_lat
        ext_long, ext_lat = f_long, f_lat

    def deriv(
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
        c = cos(yaw)
        s = sin(yaw)
        dx = vx * c - vy * s
        dy = vx * s + vy * c
        # longitudinal force: brake and rolling resistance fade out near standstill
        fade = vx * inv_stop if vx < STOP_V else 1.0
        if fx >= 0.0:
            f_long = fx - roll * fade - drag * vx * abs(vx) + ext_long
        else:
            f_long = fx * fade - roll * fade - drag * vx * abs(vx) + ext_long
        w = (vx - v_lo) * inv_blend if dynamic else 0.0
        if w < 1.0:
            # kinematic right-hand side
            t = tan(delta)
            ax = f_long * inv_m
            dkin = (ax * t + vx * ddelta * (1.0 + t * t)) * inv_l
            dvx_k = ax
            dvy_k = lr * dkin + (vx * lr * t * inv_l - vy) * inv_kt
            dr_k = dkin + (vx * t * inv_l - r) * inv_kt
            if w <= 0.0:
                return dx, dy, r, dvx_k, dvy_k, dr_k
        af = delta - atan2(vy + lf * r, vx)
        ar = -atan2(vy - lr * r, vx)
        if linear:
            fyf = cf * af
            fyr = cr * ar
        else:
            z = tan(af)
            if abs(z) >= zsl_f:
                fyf = copysign(fmax_f, z)
            else:
                fyf = cf * z - kf2 * abs(z) * z + kf3 * z * z * z
            z = tan(ar)
            if abs(z) >= zsl_r:
                fyr = copysign(fmax_r, z)
            else:
                fyr = cr * z - kr2 * abs(z) * z + kr3 * z * z * z
        cd = cos(delta)
        fyf_c = fyf * cd
        dvx = r * vy + (f_long - fyf * sin(delta)) * inv_m
        dvy = -r * vx + (fyf_c + fyr + ext_lat) * inv_m
        dr = (lf * fyf_c - lr * fyr) * inv_iz
        if w >= 1.0:
            return dx, dy, r, dvx, dvy, dr
        k = 1.0 - w
        return (
            dx,
            dy,
            r,
            w * dvx + k * dvx_k,
            w * dvy + k * dvy_k,
            w * dr + k * dr_k,
        )

    deriv.set_external = set_external  # type: ignore[attr-defined]
    return deriv


def _make_step(f: Deriv) -> Stepper:
    def step(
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
        k1 = f(x, y, yaw, vx, vy, r, delta, ddelta, fx)
        k2 = f(
            x + h * k1[0],
            y + h * k1[1],
            yaw + h * k1[2],
            vx + h * k1[3],
            vy + h * k1[4],
            r + h * k1[5],
            dm,
            ddelta,
            fx,
        )
        k3 = f(
            x + h * k2[0],
            y + h * k2[1],
            yaw + h * k2[2],
            vx + h * k2[3],
            vy + h * k2[4],
            r + h * k2[5],
            dm,
            ddelta,
            fx,
        )
        k4 = f(
            x + dt * k3[0],
            y + dt * k3[1],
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

    return step
