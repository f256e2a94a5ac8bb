"""The MPC's Gauss–Newton step, compiled: the prediction and its sensitivities, the condensed
QP, and the iterations, in one call per control period.

The problem is :mod:`pathbench.control.trackers.mpc_problem`'s (the same parameter vector
``p``, residuals and constraints): the commands ``u`` are the only variables, the cost is
``Σ r(u)²`` with the residuals ``[√w_cte e_y,k+1, √w_psi e_ψ,k+1, √w_delta u_k,
√w_ddelta (u_k − u_{k−1})]`` per step. Each iteration linearises ``r`` at ``u``: ``J`` is
``∂r/∂u``, rolled forward exactly with the prediction (forward sensitivities of the midpoint
rule for the kinematic model; the Markov parameters ``A_dᵐ B_d`` for the linear dynamic
one), and the condensed QP ``min ½ Δᵀ(2JᵀJ)Δ + (2Jᵀr)ᵀΔ`` under the box and rate
constraints is solved by :func:`pathbench.control.trackers.mpc_qp.solve`. The structure of
``J`` is used: its ``e_y`` and ``e_ψ`` rows are lower triangular, its ``u`` rows the identity
and the difference operator, so ``2JᵀJ`` costs ``n³/3`` flops instead of ``4n³``.

Plain Python of floats and NumPy arrays, compiled by :func:`pathbench.core.jit.kernels`.
"""

from __future__ import annotations

import math

import numpy as np

from pathbench.control.trackers.mpc_qp import OK, solve

N_HEAD = 9  #: length of mpc_problem.HEAD
N_KIN = 5  #: length of MODEL_P["kinematic"]
N_DYN = 37  #: length of MODEL_P["dynamic"]


def _kin_f(
    ey: float, ep: float, d: float, kk: float, v: float, lr: float, wb: float
) -> tuple[float, float, float, float, float, float, float, float]:
    """The kinematic error dynamics ``(ė_y, ė_ψ)`` and their partial derivatives
    ``(∂ė_y/∂e_y, ∂ė_y/∂e_ψ, ∂ė_y/∂δ, ∂ė_ψ/∂e_y, ∂ė_ψ/∂e_ψ, ∂ė_ψ/∂δ)``."""
    t = math.tan(d)
    a = lr * t / wb
    beta = math.atan(a)
    dbeta = lr / wb * (1.0 + t * t) / (1.0 + a * a)
    c = math.cos(ep + beta)
    s = math.sin(ep + beta)
    den = 1.0 - kk * ey
    fy = v * s
    sdot = v * c / den
    sd_y = v * c * kk / (den * den)
    sd_p = -v * s / den
    sd_d = -v * s * dbeta / den
    cb = math.cos(beta)
    sb = math.sin(beta)
    fp = v * cb * t / wb - kk * sdot
    fp_d = v / wb * (cb * (1.0 + t * t) - sb * dbeta * t) - kk * sd_d
    return fy, fp, 0.0, v * c, v * c * dbeta, -kk * sd_y, -kk * sd_p, fp_d


def _kinematic(
    u: np.ndarray, p: np.ndarray, ey_o: np.ndarray, ep_o: np.ndarray, jy: np.ndarray, jp: np.ndarray
) -> None:
    """Roll the kinematic prediction out from ``u``: ``e_y, e_ψ`` after each step and their
    sensitivities ``jy[k, j] = ∂e_y,k+1/∂u_j`` (``j ≤ k``; midpoint rule, lag exact)."""
    n = u.shape[0]
    ey, ep, v, da = p[0], p[1], p[3], p[8]
    m0 = N_HEAD
    lr, wb, h, decay, half = p[m0], p[m0 + 1], p[m0 + 2], p[m0 + 3], p[m0 + 4]
    k0 = m0 + N_KIN
    sy = np.zeros(n)
    sp = np.zeros(n)
    sd = np.zeros(n)
    for k in range(n):
        kk = p[k0 + k]
        d_mid = u[k] + (da - u[k]) * half
        d_end = u[k] + (da - u[k]) * decay
        f1y, f1p, a1y, a1p, a1d, b1y, b1p, b1d = _kin_f(ey, ep, da, kk, v, lr, wb)
        eym = ey + h / 2 * f1y
        epm = ep + h / 2 * f1p
        f2y, f2p, a2y, a2p, a2d, b2y, b2p, b2d = _kin_f(eym, epm, d_mid, kk, v, lr, wb)
        for j in range(k + 1):
            own = 1.0 if j == k else 0.0
            sym = sy[j] + h / 2 * (a1y * sy[j] + a1p * sp[j] + a1d * sd[j])
            spm = sp[j] + h / 2 * (b1y * sy[j] + b1p * sp[j] + b1d * sd[j])
            sdm = half * sd[j] + (1.0 - half) * own
            sy[j] = sy[j] + h * (a2y * sym + a2p * spm + a2d * sdm)
            sp[j] = sp[j] + h * (b2y * sym + b2p * spm + b2d * sdm)
            sd[j] = decay * sd[j] + (1.0 - decay) * own
            jy[k, j] = sy[j]
            jp[k, j] = sp[j]
        ey = ey + h * f2y
        ep = ep + h * f2p
        da = d_end
        ey_o[k] = ey
        ep_o[k] = ep


def _dynamic(
    u: np.ndarray, p: np.ndarray, ey_o: np.ndarray, ep_o: np.ndarray, jy: np.ndarray, jp: np.ndarray
) -> None:
    """Roll the linear dynamic prediction ``z⁺ = A_d z + B_d u + E_d κ`` out from ``u``, and
    its sensitivities from the Markov parameters ``A_dᵐ B_d``."""
    n = u.shape[0]
    m0 = N_HEAD
    ad = np.empty((5, 5))
    for c in range(5):  # column-major in p
        for r in range(5):
            ad[r, c] = p[m0 + 2 + 5 * c + r]
    b0 = m0 + 27
    e0 = m0 + 32
    k0 = m0 + N_DYN
    z = np.empty(5)
    zn = np.empty(5)
    z[0], z[1], z[2], z[3], z[4] = p[0], p[m0], p[1], p[m0 + 1], p[8]
    for k in range(n):
        for r in range(5):
            v = p[b0 + r] * u[k] + p[e0 + r] * p[k0 + k]
            for c in range(5):
                v += ad[r, c] * z[c]
            zn[r] = v
        for r in range(5):
            z[r] = zn[r]
        ey_o[k] = z[0]
        ep_o[k] = z[2]
    mk = np.empty(5)
    for r in range(5):
        mk[r] = p[b0 + r]
    for lag in range(n):  # ∂z_{k+1}/∂u_j = A_d^(k−j) B_d
        for k in range(lag, n):
            jy[k, k - lag] = mk[0]
            jp[k, k - lag] = mk[2]
        for r in range(5):
            v = 0.0
            for c in range(5):
                v += ad[r, c] * mk[c]
            zn[r] = v
        for r in range(5):
            mk[r] = zn[r]


def _condense(
    u: np.ndarray,
    p: np.ndarray,
    ey: np.ndarray,
    ep: np.ndarray,
    jy: np.ndarray,
    jp: np.ndarray,
    hh: np.ndarray,
    gg: np.ndarray,
) -> None:
    """``H = 2JᵀJ`` and ``g = 2Jᵀr`` of the residuals at ``u``."""
    n = u.shape[0]
    wy, wp, wd, wdd = p[4] * p[4], p[5] * p[5], p[6] * p[6], p[7] * p[7]
    for i in range(n):
        for j in range(i, n):
            hh[i, j] = 0.0
        gg[i] = 0.0
    # rank-one updates row by row (independent sums, not one long dependent chain)
    for k in range(n):
        for i in range(k + 1):
            a = wy * jy[k, i]
            b = wp * jp[k, i]
            for j in range(i, k + 1):
                hh[i, j] += a * jy[k, j] + b * jp[k, j]
            gg[i] += a * ey[k] + b * ep[k]
    for i in range(n):
        du = u[i] - (u[i - 1] if i > 0 else p[2])
        du_next = u[i + 1] - u[i] if i < n - 1 else 0.0
        gg[i] = 2.0 * (gg[i] + wd * u[i] + wdd * (du - du_next))
        for j in range(i, n):
            hh[i, j] *= 2.0
        hh[i, i] += 2.0 * (wd + wdd * (2.0 if i < n - 1 else 1.0))
        if i < n - 1:
            hh[i, i + 1] -= 2.0 * wdd
    for i in range(n):
        for j in range(i):
            hh[i, j] = hh[j, i]


def gn_step(
    model: int,
    u: np.ndarray,
    p: np.ndarray,
    lbx: np.ndarray,
    ubx: np.ndarray,
    lbg: np.ndarray,
    ubg: np.ndarray,
    shift: float,
    min_iters: int,
    max_iters: int,
    tol: float,
    lam_x: np.ndarray,
    lam_a: np.ndarray,
    info: np.ndarray,
) -> int:
    """Gauss–Newton iterations from ``u`` shifted by ``shift`` of a step (linear
    interpolation, the last value held; ``u`` is updated in place) until the step is below
    ``tol`` after at least ``min_iters`` (``max_iters`` at most); ``model`` 0 kinematic,
    1 dynamic.

    Returns the QP's status of the last iteration (:data:`~pathbench.control.trackers.mpc_qp.OK`
    = 0); ``info`` = ``[largest component of the last step, stationarity residual of the last
    QP, largest constraint violation of u (NaN if u is not finite), iterations]``.
    """
    n = u.shape[0]
    ey = np.empty(n)
    ep = np.empty(n)
    jy = np.zeros((n, n))
    jp = np.zeros((n, n))
    hh = np.empty((n, n))
    gg = np.empty(n)
    lo = np.empty(n)
    hi = np.empty(n)
    rlo = np.empty(n)
    rhi = np.empty(n)
    step = np.empty(n)
    status = OK
    last = math.inf
    kkt = math.inf
    for k in range(n - 1):
        u[k] = u[k] + shift * (u[k + 1] - u[k])
    it = 0
    while it < max_iters:
        if model == 0:
            _kinematic(u, p, ey, ep, jy, jp)
        else:
            _dynamic(u, p, ey, ep, jy, jp)
        _condense(u, p, ey, ep, jy, jp, hh, gg)
        for k in range(n):
            du = u[k] - (u[k - 1] if k > 0 else p[2])
            lo[k] = lbx[k] - u[k]
            hi[k] = ubx[k] - u[k]
            rlo[k] = lbg[k] - du
            rhi[k] = ubg[k] - du
        status = solve(hh, gg, lo, hi, rlo, rhi, step, lam_x, lam_a)
        it += 1
        if status != OK:
            break
        last = 0.0
        kkt = 0.0
        for i in range(n):
            u[i] += step[i]
            last = max(last, abs(step[i]))
            v = gg[i] + lam_x[i] + lam_a[i] - (lam_a[i + 1] if i < n - 1 else 0.0)
            for j in range(n):
                v += hh[i, j] * step[j]
            kkt = max(kkt, abs(v))
        if it >= min_iters and last < tol:
            break
    viol = 0.0
    for k in range(n):
        du = u[k] - (u[k - 1] if k > 0 else p[2])
        viol = max(viol, abs(u[k]) - ubx[k], du - ubg[k], lbg[k] - du)
        if not math.isfinite(u[k]):
            viol = math.nan
    info[0], info[1], info[2], info[3] = last, kkt, viol, it
    return status


_VEC = "float64[::1]"
_MAT = "float64[:, ::1]"
SIGNATURES = {
    "_kin_f": "UniTuple(float64, 8)(" + ", ".join(["float64"] * 7) + ")",
    "_kinematic": f"void({_VEC}, {_VEC}, {_VEC}, {_VEC}, {_MAT}, {_MAT})",
    "_dynamic": f"void({_VEC}, {_VEC}, {_VEC}, {_VEC}, {_MAT}, {_MAT})",
    "_condense": f"void({_VEC}, {_VEC}, {_VEC}, {_VEC}, {_MAT}, {_MAT}, {_MAT}, {_VEC})",
    "gn_step": f"int64(int64, {', '.join([_VEC] * 6)}, float64, int64, int64, float64, "
    f"{_VEC}, {_VEC}, {_VEC})",
}


def compiled() -> tuple:
    """``(solve, gn_step)`` compiled in this process (:func:`pathbench.core.jit.kernels`);
    the Python functions when the JIT is off."""
    from pathbench.control.trackers import mpc_qp
    from pathbench.core.jit import kernels

    fns = kernels(
        *((getattr(mpc_qp, k), s) for k, s in mpc_qp.SIGNATURES.items()),
        *((globals()[k], s) for k, s in SIGNATURES.items()),
    )
    return fns[len(mpc_qp.SIGNATURES) - 1], fns[-1]
