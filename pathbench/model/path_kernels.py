"""A path's evaluation and projection as plain functions of arrays, compiled for the hot loop.

:class:`pathbench.model.path.Path` keeps its segments as one float array ``segs`` (a row
per segment: ``kind, s0, length`` and the segment's figures, zero-padded to 11 columns),
their start arc lengths ``s0``, the scalars ``meta`` (:data:`META`) and the dense samples
of one lap ``gs, gx, gy``; these functions read them (compiled, as NumPy arrays; in Python,
as the path's lists and tuples of the same floats, which Python indexes faster).
:func:`compiled` compiles them with numba (:func:`pathbench.core.jit.kernels`: bit-identical
to this source, ``PATHBENCH_JIT=0`` runs the source), so the simulator's projection of every
control step runs as machine code.

Segment rows (``u`` the arc length within the segment)::

    line   0, s0, length, x0, y0, θ
    arc    1, s0, length, x0, y0, θ0, κ
    cubic  2, s0, length, ax, bx, cx, dx, ay, by, cy, dy   (x(u) = ((dx u + cx) u + bx) u + ax)
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

_LINE, _ARC, _CUBIC = 0.0, 1.0, 2.0
_TWO_PI = 2.0 * math.pi
#: the layout of ``meta``
META = ("length", "closed", "window", "lap_length", "sx", "sy", "sth", "ex", "ey", "eth")
N_COLS = 11  #: columns of ``segs``


def wrap(a: float) -> float:
    """Wrap an angle to [−π, π) [rad]."""
    return (a + math.pi) % _TWO_PI - math.pi


def eval_seg(segs: np.ndarray, i: int, u: float) -> tuple[float, float, float, float]:
    """``(x, y, heading, curvature)`` of segment ``i`` at ``u``."""
    kind = segs[i][0]
    if kind == _LINE:
        th = segs[i][5]
        return segs[i][3] + u * math.cos(th), segs[i][4] + u * math.sin(th), th, 0.0
    if kind == _ARC:
        th0, k = segs[i][5], segs[i][6]
        th = th0 + k * u
        return (
            segs[i][3] + (math.sin(th) - math.sin(th0)) / k,
            segs[i][4] - (math.cos(th) - math.cos(th0)) / k,
            wrap(th),
            k,
        )
    ax, bx, cx, dx = segs[i][3], segs[i][4], segs[i][5], segs[i][6]
    ay, by, cy, dy = segs[i][7], segs[i][8], segs[i][9], segs[i][10]
    x = ((dx * u + cx) * u + bx) * u + ax
    y = ((dy * u + cy) * u + by) * u + ay
    x1 = (3.0 * dx * u + 2.0 * cx) * u + bx
    y1 = (3.0 * dy * u + 2.0 * cy) * u + by
    x2 = 6.0 * dx * u + 2.0 * cx
    y2 = 6.0 * dy * u + 2.0 * cy
    v2 = x1 * x1 + y1 * y1
    return x, y, math.atan2(y1, x1), (x1 * y2 - y1 * x2) / (v2 * math.sqrt(v2))


def index(s0: np.ndarray, s: float) -> int:
    """The segment holding ``s``: ``bisect_right(s0, s) − 1``, at least 0."""
    lo = 0
    hi = len(s0)
    while lo < hi:
        mid = (lo + hi) // 2
        if s < s0[mid]:
            hi = mid
        else:
            lo = mid + 1
    return lo - 1 if lo > 0 else 0


def evaluate(
    segs: np.ndarray, s0: np.ndarray, meta: np.ndarray, s: float
) -> tuple[float, float, float, float]:
    """``(x, y, heading, curvature)`` at arc length ``s``; beyond the ends of an open path
    along its end tangents, periodic on a closed one."""
    length = meta[0]
    if meta[1] != 0.0 and not 0.0 <= s <= length:
        s %= length
    if s < 0.0:
        x, y, th = meta[4], meta[5], meta[6]
        return x + s * math.cos(th), y + s * math.sin(th), th, 0.0
    if s > length:
        x, y, th = meta[7], meta[8], meta[9]
        d = s - length
        return x + d * math.cos(th), y + d * math.sin(th), th, 0.0
    i = index(s0, s)
    return eval_seg(segs, i, s - s0[i])


def project_seg(segs: np.ndarray, i: int, px: float, py: float, u: float) -> float:
    """Local parameter of the closest point of segment ``i`` (unclamped): exact on lines
    and arcs, Newton's method (8 steps at most) on cubics."""
    kind = segs[i][0]
    if kind == _LINE:
        th = segs[i][5]
        return (px - segs[i][3]) * math.cos(th) + (py - segs[i][4]) * math.sin(th)
    if kind == _ARC:
        x0, y0, th0, k = segs[i][3], segs[i][4], segs[i][5], segs[i][6]
        cx = x0 - math.sin(th0) / k
        cy = y0 + math.cos(th0) / k
        # polar angle of p about the centre, relative to the angle at the guess
        th_g = th0 + k * u
        # the radius vector at parameter u points at th_g - pi/2 (k > 0) or th_g + pi/2
        phi_g = th_g - math.copysign(0.5 * math.pi, k)
        phi_p = math.atan2(py - cy, px - cx)
        return u + wrap(phi_p - phi_g) / k
    ax, bx, cx, dx = segs[i][3], segs[i][4], segs[i][5], segs[i][6]
    ay, by, cy, dy = segs[i][7], segs[i][8], segs[i][9], segs[i][10]
    for _ in range(8):
        x = ((dx * u + cx) * u + bx) * u + ax - px
        y = ((dy * u + cy) * u + by) * u + ay - py
        x1 = (3.0 * dx * u + 2.0 * cx) * u + bx
        y1 = (3.0 * dy * u + 2.0 * cy) * u + by
        x2 = 6.0 * dx * u + 2.0 * cx
        y2 = 6.0 * dy * u + 2.0 * cy
        f = x * x1 + y * y1
        fp = x1 * x1 + y1 * y1 + x * x2 + y * y2
        if fp <= 1e-12:
            fp = x1 * x1 + y1 * y1
        du = f / fp
        u -= du
        if abs(du) < 1e-10:
            break
    return u


def walk(
    segs: np.ndarray, s0: np.ndarray, meta: np.ndarray, px: float, py: float, s_guess: float
) -> float:
    """Local search from ``s_guess``; NaN if it leaves the window of ``meta`` around it. On a
    closed path the walk crosses the seam (the lap offset ``off`` keeps ``s`` continuous)."""
    n = len(segs)
    length = meta[0]
    closed = meta[1] != 0.0
    off = math.floor(s_guess / length) * length if closed else 0.0
    i = index(s0, min(max(s_guess - off, 0.0), length))
    u = min(max(s_guess - off - s0[i], 0.0), segs[i][2])
    lo_s = s_guess - meta[2]
    hi_s = s_guess + meta[2]
    came_from = 0
    seg_len = segs[i][2]
    while True:
        seg_len = segs[i][2]
        u = project_seg(segs, i, px, py, u)
        if u < 0.0 and (i > 0 or closed):
            if came_from == -1:  # bounced between two segments: the join is closest
                return off + s0[i]
            i -= 1
            if i < 0:
                i, off = n - 1, off - length
            u = segs[i][2]
            came_from = 1
        elif u > seg_len and (i < n - 1 or closed):
            if came_from == 1:
                return off + s0[i] + seg_len
            i += 1
            if i == n:
                i, off = 0, off + length
            u = 0.0
            came_from = -1
        else:
            break
        if off + s0[i] > hi_s or off + s0[i] + segs[i][2] < lo_s:
            return math.nan
    if i == 0 and u < 0.0:  # on the start tangent
        return 0.0 + (px - meta[4]) * math.cos(meta[6]) + (py - meta[5]) * math.sin(meta[6])
    if i == n - 1 and u > seg_len:  # on the end tangent
        return length + (px - meta[7]) * math.cos(meta[9]) + (py - meta[8]) * math.sin(meta[9])
    s = off + s0[i] + u
    return s if lo_s <= s <= hi_s else math.nan


def search(
    segs: np.ndarray,
    s0: np.ndarray,
    meta: np.ndarray,
    gs: np.ndarray,
    gx: np.ndarray,
    gy: np.ndarray,
    px: float,
    py: float,
    s_hint: float,
    has_hint: bool,
) -> float:
    """Search the whole of one lap, then (several laps) take the lap nearest the hint."""
    j = 0
    best = math.inf
    for m in range(len(gs)):
        d2 = (gx[m] - px) ** 2 + (gy[m] - py) ** 2
        if d2 < best:
            best, j = d2, m
    s = walk(segs, s0, meta, px, py, gs[j])
    if s != s:
        s = gs[j]
    if meta[1] != 0.0:
        lap = meta[3]
        s = s + round((s_hint - s) / lap) * lap if has_hint else s % lap
    return s


def project(
    segs: np.ndarray,
    s0: np.ndarray,
    meta: np.ndarray,
    gs: np.ndarray,
    gx: np.ndarray,
    gy: np.ndarray,
    x: float,
    y: float,
    s_hint: float,
    has_hint: bool,
) -> tuple[float, float, float, float, float, float]:
    """``(s, cte, heading, curvature, x, y)`` of the closest point to ``(x, y)``, searched
    from ``s_hint`` if ``has_hint`` (the whole path when that search leaves the window)."""
    s = walk(segs, s0, meta, x, y, s_hint) if has_hint else math.nan
    if s != s:
        s = search(segs, s0, meta, gs, gx, gy, x, y, s_hint, has_hint)
    px, py, th, k = evaluate(segs, s0, meta, s)
    cte = (y - py) * math.cos(th) - (x - px) * math.sin(th)
    return s, cte, th, k, px, py


def curvature_at(gs: np.ndarray, gk: np.ndarray, meta: np.ndarray, q: float) -> float:
    """The curvature at ``q``, linear between the samples ``gk`` at ``gs`` (the formula of
    :func:`numpy.interp`); periodic on a closed path, 0 beyond the ends of an open one."""
    n = len(gs)
    if meta[1] != 0.0:
        q = q % meta[3]
    elif not gs[0] <= q <= gs[n - 1]:
        return 0.0 if q == q else q
    if q == gs[n - 1]:
        return gk[n - 1]
    j = min(int(q / (gs[1] - gs[0])), n - 2)
    while j > 0 and gs[j] > q:
        j -= 1
    while j < n - 2 and gs[j + 1] <= q:
        j += 1
    slope = (gk[j + 1] - gk[j]) / (gs[j + 1] - gs[j])
    return slope * (q - gs[j]) + gk[j]


def preview(
    gs: np.ndarray, gk: np.ndarray, meta: np.ndarray, s: float, ds: float, out: np.ndarray
) -> None:
    """``out[k]`` = the curvature at ``s + ds (k + ½)`` (an MPC's preview)."""
    for k in range(out.shape[0]):
        out[k] = curvature_at(gs, gk, meta, s + ds * (k + 0.5))


def curvatures(
    gs: np.ndarray, gk: np.ndarray, meta: np.ndarray, q: np.ndarray, out: np.ndarray
) -> None:
    """``out[k]`` = the curvature at ``q[k]``."""
    for k in range(out.shape[0]):
        out[k] = curvature_at(gs, gk, meta, q[k])


_A = "float64[::1]"
_M = "float64[:, ::1]"
_F4 = "UniTuple(float64, 4)"
SIGNATURES = {
    "wrap": "float64(float64)",
    "eval_seg": f"{_F4}({_M}, int64, float64)",
    "index": f"int64({_A}, float64)",
    "evaluate": f"{_F4}({_M}, {_A}, {_A}, float64)",
    "project_seg": f"float64({_M}, int64, float64, float64, float64)",
    "walk": f"float64({_M}, {_A}, {_A}, float64, float64, float64)",
    "search": f"float64({_M}, {_A}, {_A}, {_A}, {_A}, {_A}, float64, float64, float64, boolean)",
    "project": f"UniTuple(float64, 6)({_M}, {_A}, {_A}, {_A}, {_A}, {_A}, float64, float64, "
    "float64, boolean)",
    "curvature_at": f"float64({_A}, {_A}, {_A}, float64)",
    "preview": f"void({_A}, {_A}, {_A}, float64, float64, {_A})",
    "curvatures": f"void({_A}, {_A}, {_A}, {_A}, {_A})",
}


_LOADED: dict[str, Callable[..., Any]] = {}


def compiled() -> dict[str, Callable[..., Any]]:
    """These functions by name, compiled in this process on first use (the Python functions
    when the JIT is off)."""
    if not _LOADED:
        from pathbench.core.jit import kernels

        names = list(SIGNATURES)
        fns = kernels(*((globals()[k], SIGNATURES[k]) for k in names))
        _LOADED.update(zip(names, fns, strict=True))
    return _LOADED


def is_compiled() -> bool:
    """Whether this process has compiled the kernels (False: not yet, or the JIT is off)."""
    return bool(_LOADED) and _LOADED["project"] is not project
