"""The MPC's dense QP: a Goldfarb–Idnani dual active-set solver for the condensed problem.

::

    min ½ xᵀ G x + aᵀ x   s.t.   lo ≤ x ≤ hi,   rlo ≤ D x ≤ rhi

with ``G`` (n × n) positive definite and ``D`` the first-difference operator of a command
sequence, ``(D x)_0 = x_0`` and ``(D x)_k = x_k − x_{k−1}``: the box and rate constraints of
:mod:`pathbench.control.trackers.mpc`. Goldfarb & Idnani's method (Math. Programming 27,
1983; the algorithm of R's ``quadprog``) starts from the unconstrained minimum and adds the
most violated constraint at a time, keeping ``J = L⁻ᵀ Q`` and the upper-triangular ``R``
(``Jᵀ N = [R; 0]``, ``N`` the active normals) by Givens rotations; it is exact when it ends
(no tolerance on stationarity) and needs no feasible start. For n = 20 the Cholesky factor
and ``J`` cost about 5 000 flops; each constraint added or dropped ``O(n²)``.

Plain Python of floats and NumPy arrays, compiled by :func:`pathbench.core.jit.kernels`
(bit-identical to this source; ``PATHBENCH_JIT=0`` runs the source). The constraint normals
are never formed: constraint ``i`` is of kind ``i // n`` (lower box, upper box, lower rate,
upper rate) on command ``i % n``.

Examples
--------
Two commands, the unconstrained minimum at (1, 2), both rates bounded by 0.5 from a
previous command of 0: both rate bounds are active, with multipliers 3 and 2 (stationarity
``G x + a + Dᵀ λ = 0``):

>>> import numpy as np
>>> G = np.array([[2.0, 0.0], [0.0, 2.0]]); a = np.array([-2.0, -4.0])  # minimum at (1, 2)
>>> x = np.zeros(2); lam_x = np.zeros(2); lam_a = np.zeros(2)
>>> status = solve(G, a, np.full(2, -1.5), np.full(2, 1.5), np.full(2, -0.5),
...                np.full(2, 0.5), x, lam_x, lam_a)
>>> status, x.round(6).tolist(), lam_x.round(6).tolist(), lam_a.round(6).tolist()
(0, [0.5, 1.0], [0.0, 0.0], [3.0, 2.0])
"""

from __future__ import annotations

import math

import numpy as np

#: a constraint counts as violated below this slack (the bounds are angles in rad)
VIOLATION = 1e-12
#: ``zᵀn`` below this: the new normal is a combination of the active ones
DEPENDENT = 1e-14

OK, INDEFINITE, INFEASIBLE, ITERATIONS = 0, 1, 2, 3  #: :func:`solve`'s return codes


def _normal_dot(kind: int, k: int, jt: np.ndarray, col: int) -> float:
    """``J[:, col]ᵀ n_i`` for constraint ``i`` of ``kind`` on command ``k``."""
    v = jt[k, col]
    if kind >= 2 and k > 0:
        v = v - jt[k - 1, col]
    return v if kind % 2 == 0 else -v


def _slack(
    kind: int,
    k: int,
    x: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    rlo: np.ndarray,
    rhi: np.ndarray,
) -> float:
    """``n_iᵀ x − b_i`` of constraint ``i`` (negative: violated)."""
    if kind < 2:
        return x[k] - lo[k] if kind == 0 else hi[k] - x[k]
    dx = x[k] - x[k - 1] if k > 0 else x[k]
    return dx - rlo[k] if kind == 2 else rhi[k] - dx


def _rotate_cols(m: np.ndarray, i: int, j: int, c: float, s: float) -> None:
    """Columns ``i, j`` of ``m`` ← ``c m_i + s m_j, −s m_i + c m_j``."""
    for r in range(m.shape[0]):
        t1 = m[r, i]
        t2 = m[r, j]
        m[r, i] = c * t1 + s * t2
        m[r, j] = -s * t1 + c * t2


def _cholesky(g: np.ndarray, low: np.ndarray) -> bool:
    """``G = L Lᵀ`` into ``low`` (lower triangular); False if ``G`` is not positive definite."""
    n = g.shape[0]
    for j in range(n):
        d = g[j, j]
        for k in range(j):
            d -= low[j, k] * low[j, k]
        if not d > 0.0:
            return False
        d = math.sqrt(d)
        low[j, j] = d
        for i in range(j + 1, n):
            v = g[i, j]
            for k in range(j):
                v -= low[i, k] * low[j, k]
            low[i, j] = v / d
    return True


def _unconstrained(low: np.ndarray, a: np.ndarray, x: np.ndarray) -> None:
    """``x = −G⁻¹ a`` by two triangular solves: ``L w = a``, ``Lᵀ x = −w``."""
    n = a.shape[0]
    w = np.zeros(n)
    for i in range(n):
        v = a[i]
        for k in range(i):
            v -= low[i, k] * w[k]
        w[i] = v / low[i, i]
    for i in range(n - 1, -1, -1):
        v = -w[i]
        for k in range(i + 1, n):
            v -= low[k, i] * x[k]
        x[i] = v / low[i, i]


def _inverse_transpose(low: np.ndarray, jt: np.ndarray) -> None:
    """``J = L⁻ᵀ`` (upper triangular): ``Lᵀ J = I`` column by column."""
    n = low.shape[0]
    for c in range(n):
        for i in range(c, -1, -1):
            v = 1.0 if i == c else 0.0
            for k in range(i + 1, c + 1):
                v -= low[k, i] * jt[k, c]
            jt[i, c] = v / low[i, i]


def _worst(x: np.ndarray, lo: np.ndarray, hi: np.ndarray, rlo: np.ndarray, rhi: np.ndarray) -> int:
    """The most violated constraint (by more than :data:`VIOLATION`), −1 if none."""
    n = x.shape[0]
    p = -1
    worst = -VIOLATION
    for i in range(4 * n):
        s = _slack(i // n, i % n, x, lo, hi, rlo, rhi)
        if s < worst:
            worst, p = s, i
    return p


def _add(jt: np.ndarray, r_mat: np.ndarray, d: np.ndarray, q: int) -> None:
    """Make the constraint with ``d = Jᵀ n`` the ``q``-th active one: rotate ``d[q:]`` into
    ``d[q]`` (the same rotations on ``J``'s columns) and append ``d[:q + 1]`` to ``R``."""
    n = d.shape[0]
    for c in range(n - 1, q, -1):
        if d[c] != 0.0:
            h = math.sqrt(d[c - 1] * d[c - 1] + d[c] * d[c])
            cs, sn = d[c - 1] / h, d[c] / h
            d[c - 1], d[c] = h, 0.0
            _rotate_cols(jt, c - 1, c, cs, sn)
    for j in range(q + 1):
        r_mat[j, q] = d[j]


def _drop(
    jt: np.ndarray, r_mat: np.ndarray, active: np.ndarray, u: np.ndarray, drop: int, q: int
) -> None:
    """Remove active constraint ``drop`` of ``q``: shift ``R``'s columns and the lists left,
    then restore ``R``'s triangle by rotations (the same on ``J``'s columns)."""
    for j in range(drop, q - 1):
        active[j] = active[j + 1]
        u[j] = u[j + 1]
        for i in range(q):
            r_mat[i, j] = r_mat[i, j + 1]
    for i in range(q):
        r_mat[i, q - 1] = 0.0
    for j in range(drop, q - 1):
        h = math.sqrt(r_mat[j, j] * r_mat[j, j] + r_mat[j + 1, j] * r_mat[j + 1, j])
        cs, sn = r_mat[j, j] / h, r_mat[j + 1, j] / h
        for c in range(j, q - 1):
            t1 = r_mat[j, c]
            t2 = r_mat[j + 1, c]
            r_mat[j, c] = cs * t1 + sn * t2
            r_mat[j + 1, c] = -sn * t1 + cs * t2
        _rotate_cols(jt, j, j + 1, cs, sn)


def _directions(
    jt: np.ndarray, r_mat: np.ndarray, d: np.ndarray, q: int, z: np.ndarray, rr: np.ndarray
) -> float:
    """The primal step ``z = J₂ d₂`` and the dual step ``r = R⁻¹ d₁``; returns ``zᵀn = |d₂|²``."""
    n = d.shape[0]
    for i in range(n):
        v = 0.0
        for c in range(q, n):
            v += jt[i, c] * d[c]
        z[i] = v
    zn = 0.0
    for c in range(q, n):
        zn += d[c] * d[c]
    for j in range(q - 1, -1, -1):
        v = d[j]
        for c in range(j + 1, q):
            v -= r_mat[j, c] * rr[c]
        rr[j] = v / r_mat[j, j]
    return zn


def solve(
    g: np.ndarray,
    a: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    rlo: np.ndarray,
    rhi: np.ndarray,
    x: np.ndarray,
    lam_x: np.ndarray,
    lam_a: np.ndarray,
) -> int:
    """Solve the QP; the solution in ``x``, the multipliers in ``lam_x`` (box) and ``lam_a``
    (rate), in CasADi's sign convention (positive at an upper bound, negative at a lower).

    Returns :data:`OK`, :data:`INDEFINITE` (``g`` is not positive definite), :data:`INFEASIBLE`
    or :data:`ITERATIONS` (more than ``50 n`` steps: cycling, never seen).
    """
    n = a.shape[0]
    low = np.zeros((n, n))
    if not _cholesky(g, low):
        return INDEFINITE
    _unconstrained(low, a, x)
    for k in range(n):
        lam_x[k] = 0.0
        lam_a[k] = 0.0
    p = _worst(x, lo, hi, rlo, rhi)
    if p < 0:  # the unconstrained minimum is feasible: no J needed
        return OK
    jt = np.zeros((n, n))
    _inverse_transpose(low, jt)
    r_mat = np.zeros((n, n))
    active = np.zeros(n, dtype=np.int64)
    u = np.zeros(n + 1)
    d = np.zeros(n)
    z = np.zeros(n)
    rr = np.zeros(n)
    q = 0
    steps = 0
    while p >= 0:
        kind, kp = p // n, p % n
        up = 0.0
        while True:
            steps += 1
            if steps > 50 * n:
                return ITERATIONS
            for c in range(n):
                d[c] = _normal_dot(kind, kp, jt, c)
            zn = _directions(jt, r_mat, d, q, z, rr)
            t1 = math.inf  # partial step: the first active multiplier to reach zero
            drop = -1
            for j in range(q):
                if rr[j] > 0.0:
                    t = u[j] / rr[j]
                    if t < t1:
                        t1, drop = t, j
            t2 = -_slack(kind, kp, x, lo, hi, rlo, rhi) / zn if zn > DEPENDENT else math.inf
            t = min(t1, t2)
            if t == math.inf:
                return INFEASIBLE
            for j in range(q):
                u[j] -= t * rr[j]
            up += t
            if t2 < math.inf:
                for i in range(n):
                    x[i] += t * z[i]
            if t2 <= t1:  # full step: p becomes active
                _add(jt, r_mat, d, q)
                active[q] = p
                u[q] = up
                q += 1
                break
            _drop(jt, r_mat, active, u, drop, q)  # partial step: drop, then try p again
            q -= 1
        p = _worst(x, lo, hi, rlo, rhi)
    for j in range(q):
        i = active[j]
        kind, k = i // n, i % n
        sign = -1.0 if kind % 2 == 0 else 1.0  # a lower bound's multiplier is negative
        if kind < 2:
            lam_x[k] += sign * u[j]
        else:
            lam_a[k] += sign * u[j]
    return OK


SIGNATURES = {
    "_normal_dot": "float64(int64, int64, float64[:, ::1], int64)",
    "_slack": "float64(int64, int64, float64[::1], float64[::1], float64[::1], float64[::1], "
    "float64[::1])",
    "_rotate_cols": "void(float64[:, ::1], int64, int64, float64, float64)",
    "_cholesky": "boolean(float64[:, ::1], float64[:, ::1])",
    "_unconstrained": "void(float64[:, ::1], float64[::1], float64[::1])",
    "_inverse_transpose": "void(float64[:, ::1], float64[:, ::1])",
    "_worst": "int64(float64[::1], float64[::1], float64[::1], float64[::1], float64[::1])",
    "_add": "void(float64[:, ::1], float64[:, ::1], float64[::1], int64)",
    "_drop": "void(float64[:, ::1], float64[:, ::1], int64[::1], float64[::1], int64, int64)",
    "_directions": "float64(float64[:, ::1], float64[:, ::1], float64[::1], int64, "
    "float64[::1], float64[::1])",
    "solve": "int64(float64[:, ::1], float64[::1], float64[::1], float64[::1], float64[::1], "
    "float64[::1], float64[::1], float64[::1], float64[::1])",
}
