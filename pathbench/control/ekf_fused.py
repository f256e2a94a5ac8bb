"""The EKF's simulation step fused into one CasADi Function (compiled when possible).

:class:`pathbench.control.estimation.SensorSuite` calls :func:`filter_step` once per simulation step
instead of :class:`pathbench.control.estimation.Ekf`'s NumPy methods: the same equations in the same
order (see :mod:`pathbench.control.estimation` for them), written in CasADi SX, compiled to C by
:mod:`pathbench.core.codegen` and called through its buffer. Measured on the closed loop with
Stanley on the 1 km sinusoid at 35 km/h: 25 µs per step of filter in NumPy, under 4 µs
fused and compiled.
"""

from __future__ import annotations

from typing import Any

from pathbench.core import codegen

#: the inputs of :func:`filter_step` besides x and P: measurements and due flags
#: (``m``), and the filter's constants (``c``)
STEP_M = ("dt", "z_gyro", "z_ay", "z_enc", "z_x", "z_y", "predict", "gyro", "ay", "enc", "gnss")
STEP_C = ("lr", "c_beta", "qa", "qr", "r_enc", "r_gyro", "r_acc", "r_gnss")
_STEP: dict[str, Any] = {}


def _predict_sx(x: list[Any], P: Any, dt: Any, flag: Any, c: tuple[Any, ...]) -> tuple[Any, Any]:
    """:meth:`pathbench.control.estimation.Ekf.predict` in CasADi SX, applied when ``flag`` is 1."""
    import casadi as ca

    lr, c_beta, qa, qr = c
    yaw, w, r, g = x[2], x[3], x[4], x[6]
    v = g * w
    slow = v < 1.0
    vv = ca.if_else(slow, 1.0, v)
    dv = ca.if_else(slow, 0.0, 1.0)
    a = lr / vv - c_beta * vv
    beta_lin = r * a
    clamp = ca.fabs(beta_lin) > 0.3
    beta = ca.if_else(clamp, ca.sign(beta_lin) * 0.3, beta_lin)
    db_dv = ca.if_else(clamp, 0.0, dv * r * (-lr / (vv * vv) - c_beta))
    db_dr = ca.if_else(clamp, 0.0, a)
    th = yaw + beta
    co, si = ca.cos(th), ca.sin(th)
    dcx = co - v * si * db_dv
    dcy = si + v * co * db_dv
    F = ca.SX.eye(7)
    F[0, 2] = -v * si * dt
    F[0, 3] = g * dcx * dt
    F[0, 4] = -v * si * db_dr * dt
    F[0, 6] = w * dcx * dt
    F[1, 2] = v * co * dt
    F[1, 3] = g * dcy * dt
    F[1, 4] = v * co * db_dr * dt
    F[1, 6] = w * dcy * dt
    F[2, 4] = dt
    Pp = ca.mtimes(ca.mtimes(F, P), F.T)
    Pp[3, 3] += qa * dt
    Pp[4, 4] += qr * dt
    Pp[2, 2] += qr * dt**3 / 3.0
    Pp[2, 4] += qr * dt**2 / 2.0
    Pp[4, 2] += qr * dt**2 / 2.0
    Pp = 0.5 * (Pp + Pp.T)
    xp = list(x)
    xp[0] = x[0] + v * co * dt
    xp[1] = x[1] + v * si * dt
    xp[2] = x[2] + r * dt
    x = [ca.if_else(flag, xp[i], x[i]) for i in range(7)]
    P = ca.if_else(flag, Pp, P)
    return x, P


def filter_step() -> Any:
    """One simulation step of the EKF as a CasADi Function ``(x, P, m, c) → (x, P)``.

    The same equations as :meth:`pathbench.control.estimation.Ekf.predict` and its ``update_*``
    methods, in the same order (predict, gyro, accelerometer, encoder, GNSS x then y),
    each applied when its flag in ``m`` is 1 (an exact selection: a step without it
    leaves the numbers as they are). ``P`` is column-major. Built once per process,
    compiled when possible.
    """
    fn = _STEP.get("fn")
    if fn is not None:
        return fn
    import casadi as ca

    xs = ca.SX.sym("x", 7)
    ps = ca.SX.sym("P", 7, 7)
    m = ca.SX.sym("m", len(STEP_M))
    c = ca.SX.sym("c", len(STEP_C))
    dt, z_gyro, z_ay, z_enc, z_x, z_y = (m[i] for i in range(6))
    f_pred, f_gyro, f_ay, f_enc, f_gnss = (m[i] for i in range(6, 11))
    lr, c_beta, qa, qr, r_enc, r_gyro, r_acc, r_gnss = (c[i] for i in range(8))
    x, P = _predict_sx([xs[i] for i in range(7)], ps, dt, f_pred, (lr, c_beta, qa, qr))

    def gain(x: list[Any], P: Any, ph: Any, s: Any, innov: Any, flag: Any) -> tuple[Any, Any]:
        k = ph / s
        xn = [ca.if_else(flag, x[i] + k[i] * innov, x[i]) for i in range(7)]
        return xn, ca.if_else(flag, P - ca.mtimes(k, ph.T), P)

    # ---- gyro r + b (update_yaw_rate)
    ph = P[:, 4] + P[:, 5]
    x, P = gain(x, P, ph, ph[4] + ph[5] + r_gyro, z_gyro - (x[4] + x[5]), f_gyro)
    # ---- accelerometer v r = g w r (update_lat_accel)
    w, r, g = x[3], x[4], x[6]
    h = ca.vertcat(0.0, 0.0, 0.0, g * r, g * w, 0.0, w * r)
    ph = ca.mtimes(P, h)
    x, P = gain(x, P, ph, ca.dot(h, ph) + r_acc, z_ay - g * w * r, f_ay)
    # ---- encoder w (update_speed)
    ph = P[:, 3]
    x, P = gain(x, P, ph, ph[3] + r_enc, z_enc - x[3], f_enc)
    # ---- GNSS x, then y (update_position)
    ph = P[:, 0]
    x, P = gain(x, P, ph, ph[0] + r_gnss, z_x - x[0], f_gnss)
    ph = P[:, 1]
    x, P = gain(x, P, ph, ph[1] + r_gnss, z_y - x[1], f_gnss)
    interpreted = ca.Function(
        "pathbench_ekf_step",
        [xs, ca.vec(ps), m, c],
        [ca.vertcat(*x), ca.vec(P)],
        ["x", "P", "m", "c"],
        ["x_next", "P_next"],
    )
    fn = _STEP["fn"] = codegen.compiled(interpreted)
    _STEP["interpreted"] = interpreted
    return fn
