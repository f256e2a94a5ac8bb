"""MPC's optimisation problem, built once per shape (model, horizon) and process: the
parameter vector's layout, the problem for IPOPT, CasADi's Gauss–Newton step with qrqp
(``solver: qrqp``, the previous fast solver, kept as a reference) as one Function compiled
where possible, the cache :data:`_BUILT`, and the dynamic prediction model's
discretisation. The default solver's step is :mod:`pathbench.control.trackers.mpc_kernel`;
the tracker that solves it is :mod:`pathbench.control.trackers.mpc` (whose docstring
states the formulation).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from pathbench.control.trackers.lqr import error_model, path_rate_input
from pathbench.core import codegen
from pathbench.model.vehicle.params import VehicleParams

MODELS = ("kinematic", "dynamic")

#: the parameter vector ``p``: a common head, then the model's figures, then κ_0 … κ_{N−1}
#: (the weights enter as their square roots, the factors of the residuals: a weight of 0
#: then has a finite derivative, which IPOPT's parameter sensitivities need)
HEAD = ("e_y", "e_psi", "u_prev", "v", "sqrt_w_cte", "sqrt_w_psi", "sqrt_w_delta",
        "sqrt_w_ddelta", "delta")  # fmt: skip
MODEL_P = {
    "kinematic": ("lr", "wheelbase", "h", "decay", "half"),
    # ė_1, ė_2, then A_d (5×5, column-major), B_d (5), E_d (5)
    "dynamic": ("de_y", "de_psi", *(f"ad{i}" for i in range(25)), *(f"bd{i}" for i in range(5)),
                *(f"ed{i}" for i in range(5))),
}  # fmt: skip
GN_ITERS = {"kinematic": 2, "dynamic": 1}  #: Gauss–Newton iterations per call
GN_CALLS = 4  #: calls before falling back to IPOPT (active-set changes need more)
GN_TOL = 1e-5  #: the last step must be below this [rad] for the solution to be accepted
FEAS_TOL = 1e-6  #: constraint violation accepted from a QP solution [rad] (then clipped)
KKT_TOL = 1e-4  #: stationarity residual accepted (a failed QP inside the step shows here)


def n_params(model: str, n: int) -> int:
    """Length of the parameter vector ``p`` for ``model`` and horizon ``n``."""
    return len(HEAD) + len(MODEL_P[model]) + n


def _build_problem(model: str, n: int) -> dict[str, Any]:
    """The NLP ``{x, p, f, g, r}`` of ``model`` for horizon ``n`` (single shooting).

    ``x = u`` (the ``n`` commands); ``p`` as :data:`HEAD` + :data:`MODEL_P` + κ;
    ``g = [u_k − u_{k−1}]`` (rate constraints); ``r`` the residuals, ``f = Σ r²``. The
    states are eliminated (rolled out), which keeps the QP of each SQP iteration at ``n``
    variables — about 10x faster with qrqp than multiple shooting here.
    """
    import casadi as ca  # deferred: a slow import, needed only by MPC jobs

    u = ca.SX.sym("u", n)  # steering commands
    p = ca.SX.sym("p", n_params(model, n))
    ey, ep, u_prev, v = p[0], p[1], p[2], p[3]
    s_cte, s_psi, s_d, s_dd = p[4], p[5], p[6], p[7]  # square roots of the weights
    da = p[8]
    m0 = len(HEAD)
    kap = p[m0 + len(MODEL_P[model]) :]
    g = []
    res = []  # least-squares residuals: cost = sum(res**2)
    c_prev = u_prev
    if model == "kinematic":
        lr, wb, h, decay, half = (p[m0 + i] for i in range(5))

        def f(e_y: Any, e_p: Any, delta: Any, k: Any) -> tuple[Any, Any]:
            beta = ca.atan(lr * ca.tan(delta) / wb)
            sdot = v * ca.cos(e_p + beta) / (1 - k * e_y)
            return v * ca.sin(e_p + beta), v * ca.cos(beta) * ca.tan(delta) / wb - k * sdot

        for k in range(n):
            # midpoint rule over one step; the actual angle follows the command with the lag
            d_mid = u[k] + (da - u[k]) * half
            d_end = u[k] + (da - u[k]) * decay
            k1 = f(ey, ep, da, kap[k])
            k2 = f(ey + h / 2 * k1[0], ep + h / 2 * k1[1], d_mid, kap[k])
            ey = ey + h * k2[0]
            ep = ep + h * k2[1]
            da = d_end
            g.append(u[k] - c_prev)
            res += [s_cte * ey, s_psi * ep, s_d * u[k], s_dd * (u[k] - c_prev)]
            c_prev = u[k]
    else:
        dey, dep = p[m0], p[m0 + 1]
        ad = ca.reshape(p[m0 + 2 : m0 + 27], 5, 5)
        bd = p[m0 + 27 : m0 + 32]
        ed = p[m0 + 32 : m0 + 37]
        z = ca.vertcat(ey, dey, ep, dep, da)
        for k in range(n):
            z = ca.mtimes(ad, z) + bd * u[k] + ed * kap[k]
            g.append(u[k] - c_prev)
            res += [s_cte * z[0], s_psi * z[2], s_d * u[k], s_dd * (u[k] - c_prev)]
            c_prev = u[k]
    r = ca.vertcat(*res)
    return {"x": u, "p": p, "f": ca.sumsqr(r), "g": ca.vertcat(*g), "r": r}


def _build_step(model: str, n: int, nlp: dict[str, Any]) -> Any:
    """The Gauss–Newton SQP step as one CasADi Function (one call per control period).

    Inputs ``(w, lam_x, lam_a, p, lbx, ubx, lbg, ubg, shift)``: the previous solution and
    multipliers (shifted inside by ``shift`` of a step: linear interpolation, the last
    value held), the parameters and the bounds. Outputs ``(u, lam_x, lam_a, last, kkt,
    viol)``: the new solution and multipliers, the largest component of the last step,
    the stationarity residual ``max|H Δ + g + λx + Aᵀλa|`` of the last QP (a QP that
    failed inside the step shows here) and the largest constraint violation (NaN if any
    command is not finite).
    """
    import casadi as ca

    x, p, r, g = nlp["x"], nlp["p"], nlp["r"], nlp["g"]
    # residuals and their (sparse) Jacobian in SX; JᵀJ is formed at run time in MX,
    # a sparse product — forming it symbolically costs ~4x more instructions
    jr = ca.Function("mpc_jr", [x, p], [ca.jacobian(r, x), r, g])
    a = ca.DM(ca.Function("a", [x, p], [ca.jacobian(g, x)])(np.zeros(n), np.zeros(p.numel())))
    qp = ca.conic(
        "mpc_qp",
        "qrqp",
        {"h": ca.Sparsity.dense(n, n), "a": a.sparsity()},
        {
            "print_iter": False,
            "print_header": False,
            "print_info": False,
            "error_on_fail": False,
            "max_iter": 100,
        },
    )
    sym = {k: ca.MX.sym(k, n) for k in ("w", "lam_x", "lam_a", "lbx", "ubx", "lbg", "ubg")}
    pm = ca.MX.sym("p", p.numel())
    shift = ca.MX.sym("shift")

    def warm(v: Any) -> Any:
        if n == 1:
            return v
        return ca.vertcat(v[:-1] + shift * (v[1:] - v[:-1]), v[-1])

    u, lam_x, lam_a = warm(sym["w"]), warm(sym["lam_x"]), warm(sym["lam_a"])
    step = kkt = None
    for _ in range(GN_ITERS[model]):
        jj, rr, gv = jr(u, pm)
        hh = ca.densify(2 * ca.mtimes(jj.T, jj))
        gg = 2 * ca.mtimes(jj.T, rr)
        sol = qp(
            h=hh,
            g=gg,
            a=a,
            lbx=sym["lbx"] - u,
            ubx=sym["ubx"] - u,
            lba=sym["lbg"] - gv,
            uba=sym["ubg"] - gv,
            lam_x0=lam_x,
            lam_a0=lam_a,
        )
        step = sol["x"]
        u = u + step
        lam_x, lam_a = sol["lam_x"], sol["lam_a"]
        kkt = ca.mmax(ca.fabs(ca.mtimes(hh, step) + gg + lam_x + ca.mtimes(a.T, lam_a)))
    du = u - ca.vertcat(pm[2], u[:-1]) if n > 1 else u - pm[2]
    viol = ca.mmax(ca.vertcat(ca.fabs(u) - sym["ubx"], du - sym["ubg"], sym["lbg"] - du))
    viol = viol + 0 * ca.sum1(u)  # a NaN or inf anywhere in u makes viol NaN
    names = ("w", "lam_x", "lam_a")
    ins = [sym[k] for k in names] + [pm] + [sym[k] for k in ("lbx", "ubx", "lbg", "ubg")]
    return ca.Function(
        f"mpc_{model}_sqp{n}",
        [*ins, shift],
        [u, lam_x, lam_a, ca.mmax(ca.fabs(step)), kkt, viol],
        [*names, "p", "lbx", "ubx", "lbg", "ubg", "shift"],
        ["u", "lam_x_out", "lam_a_out", "last", "kkt", "viol"],
    )


#: problems and solvers built in this process, by model and horizon (everything else is
#: an input): a worker reuses them for every job
_BUILT: dict[tuple[str, int], dict[str, Any]] = {}


def problem(model: str, n: int) -> dict[str, Any]:
    """The NLP of a shape (:func:`_build_problem`), built once per process."""
    b = _BUILT.setdefault((model, n), {})
    if "nlp" not in b:
        b["nlp"] = _build_problem(model, n)
    return b["nlp"]


def built(model: str, n: int) -> dict[str, Any]:
    """The problem (``nlp``) and CasADi's qrqp step (``step``: compiled to C if possible,
    ``interpreted``) of a shape: the ``solver: qrqp`` reference."""
    b = _BUILT.setdefault((model, n), {})
    if "step" not in b:
        step = _build_step(model, n, problem(model, n))
        b["interpreted"] = step
        b["step"] = codegen.compiled(step, codegen.lenient_qp)
    return b


def dynamic_model(vehicle: VehicleParams, v: float, h: float) -> np.ndarray:
    """``[A_d, B_d, E_d]`` (5 × 7) of the dynamic prediction model at ``v`` [m/s], step ``h``."""
    from scipy.linalg import expm  # deferred: a slow import

    a, b = error_model(vehicle, v)
    b2 = path_rate_input(vehicle, v)
    tau = vehicle.steer_tau + vehicle.steer_delay
    big = np.zeros((7, 7))
    if tau > 0:
        big[:4, :4], big[:4, 4] = a, b[:, 0]
        big[4, 4], big[4, 5] = -1.0 / tau, 1.0 / tau
        big[:4, 6] = b2 * v
        em = expm(big * h)
        return em[:5, :]
    # no lag: the command acts at once; δ only remembers the last command
    big[:4, :4], big[:4, 5], big[:4, 6] = a, b[:, 0], b2 * v
    em = expm(big * h)
    out = np.zeros((5, 7))
    out[:4, :4], out[:4, 5:] = em[:4, :4], em[:4, 5:]
    out[4, 5] = 1.0
    return out
