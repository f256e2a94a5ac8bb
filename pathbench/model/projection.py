"""Projecting a point on a path: the closest point, searched from a hint (the hot loop) or
over the whole path, and the :class:`Projection` it returns.

:class:`Projecting` holds the projection methods of :class:`pathbench.model.path.Path`
(which inherits them; the geometry, the builders and the evaluation live there). It reads
the path's segment records, whose kinds are defined here (``_LINE``, ``_ARC``, ``_CUBIC``),
and the path's ``length``, ``closed``, ``lap_length``, ``window``, its dense samples of one
lap (``_gs``, ``_gx``, ``_gy``) and its ``evaluate`` and ``_index``.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

_LINE, _ARC, _CUBIC = 0, 1, 2
_TWO_PI = 2.0 * math.pi


def wrap_angle(a: float) -> float:
    """Wrap an angle to [−π, π) [rad]."""
    return (a + math.pi) % _TWO_PI - math.pi


class Projection(NamedTuple):
    """Result of projecting a point on a :class:`Path`.

    Attributes
    ----------
    s : float
        Arc length of the closest point [m].
    cte : float
        Signed cross-track error, positive left of the path [m].
    heading : float
        Path heading at ``s`` [rad].
    curvature : float
        Path curvature at ``s`` [1/m].
    x, y : float
        The closest point on the path [m].
    """

    s: float
    cte: float
    heading: float
    curvature: float
    x: float
    y: float


class Projecting:
    """The projection methods of :class:`pathbench.model.path.Path` (a mixin)."""

    def _project_seg(self, i: int, px: float, py: float, u: float) -> float:
        """Local parameter of the closest point of segment ``i`` (unclamped)."""
        seg = self._seg[i]
        kind = seg[0]
        if kind == _LINE:
            th = seg[5]
            return (px - seg[3]) * math.cos(th) + (py - seg[4]) * math.sin(th)
        if kind == _ARC:
            x0, y0, th0, k = seg[3], seg[4], seg[5], seg[6]
            cx = x0 - math.sin(th0) / k
            cy = y0 + math.cos(th0) / k
            # polar angle of p about the centre, relative to the angle at the guess
            th_g = th0 + k * u
            # the radius vector at parameter u points at th_g - pi/2 (k > 0) or th_g + pi/2
            phi_g = th_g - math.copysign(0.5 * math.pi, k)
            phi_p = math.atan2(py - cy, px - cx)
            return u + wrap_angle(phi_p - phi_g) / k
        _, _, _, ax, bx, cx, dx, ay, by, cy, dy = seg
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

    def _walk(self, px: float, py: float, s_guess: float) -> float | None:
        """Local search from ``s_guess``; ``None`` if it leaves the window. On a closed
        path the walk crosses the seam (the lap offset ``off`` keeps ``s`` continuous)."""
        n = len(self._seg)
        length = self.length
        closed = self.closed
        off = math.floor(s_guess / length) * length if closed else 0.0
        i = self._index(min(max(s_guess - off, 0.0), length))
        u = min(max(s_guess - off - self._s0[i], 0.0), self._seg[i][2])
        lo_s = s_guess - self.window
        hi_s = s_guess + self.window
        came_from = 0
        while True:
            seg_len = self._seg[i][2]
            u = self._project_seg(i, px, py, u)
            if u < 0.0 and (i > 0 or closed):
                if came_from == -1:  # bounced between two segments: the join is closest
                    return off + self._s0[i]
                i -= 1
                if i < 0:
                    i, off = n - 1, off - length
                u = self._seg[i][2]
                came_from = 1
            elif u > seg_len and (i < n - 1 or closed):
                if came_from == 1:
                    return off + self._s0[i] + seg_len
                i += 1
                if i == n:
                    i, off = 0, off + length
                u = 0.0
                came_from = -1
            else:
                break
            if off + self._s0[i] > hi_s or off + self._s0[i] + self._seg[i][2] < lo_s:
                return None
        if i == 0 and u < 0.0:
            return self._project_tangent(px, py, self._start, 0.0)
        if i == n - 1 and u > seg_len:
            return self._project_tangent(px, py, self._end, self.length)
        s = off + self._s0[i] + u
        return s if lo_s <= s <= hi_s else None

    @staticmethod
    def _project_tangent(
        px: float, py: float, pose: tuple[float, float, float], s0: float
    ) -> float:
        x, y, th = pose
        return s0 + (px - x) * math.cos(th) + (py - y) * math.sin(th)

    def _global(self, px: float, py: float, s_hint: float | None) -> float:
        """Search the whole of one lap, then (several laps) take the lap nearest the hint."""
        d2 = (self._gx - px) ** 2 + (self._gy - py) ** 2
        j = int(np.argmin(d2))
        s = self._walk(px, py, float(self._gs[j]))
        if s is None:
            s = float(self._gs[j])
        if self.closed:
            lap = self.lap_length
            s = s % lap if s_hint is None else s + round((s_hint - s) / lap) * lap
        return s

    def project(self, x: float, y: float, s_hint: float | None = None) -> Projection:
        """Closest point of the path to ``(x, y)``, searched near ``s_hint``.

        Parameters
        ----------
        x, y
            Point to project [m].
        s_hint
            Arc length [m] near which to search (the last projection). ``None``
            searches the whole path. If the local search leaves the window of
            ``self.window`` metres around the hint, the whole path is searched.

        Returns
        -------
        Projection
            ``s``, signed cross-track error (left +), heading, curvature, and the
            closest point. Near the ends of an open path the closest point may lie on
            the end tangents (``s < 0`` or ``s > length``); on a closed path ``s`` runs on
            across the seam, and a global search returns the lap nearest ``s_hint`` (the
            first lap without one).
        """
        s = None if s_hint is None else self._walk(x, y, s_hint)
        if s is None:
            s = self._global(x, y, s_hint)
        px, py, th, k = self.evaluate(s)
        cte = (y - py) * math.cos(th) - (x - px) * math.sin(th)
        return Projection(s, cte, th, k, px, py)

    def local_coordinates(self, x: float, y: float) -> tuple[float, float]:
        """``(s, lateral)`` of a world point [m], by a global search."""
        p = self.project(x, y, None)
        return p.s, p.cte
