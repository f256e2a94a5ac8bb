"""Projecting a point on a path: the closest point, searched from a hint (the hot loop) or
over the whole path, and the :class:`Projection` it returns.

:class:`Projecting` holds the projection methods of :class:`pathbench.model.path.Path`
(which inherits them; the geometry, the builders and the evaluation live there). The search
itself is :func:`pathbench.model.path_kernels.project`, compiled on the first projection of
a process (:func:`pathbench.core.jit.kernels`); it reads the path's segment array ``_segs``,
``_s0a``, ``_meta`` and its dense samples of one lap (``_gs``, ``_gx``, ``_gy``).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, NamedTuple

from pathbench.model import path_kernels

_LINE, _ARC, _CUBIC = 0, 1, 2
_TWO_PI = 2.0 * math.pi
_PROJECT: list[Callable[..., Any] | None] = [None]  # the compiled search, on first use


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
        fn = _PROJECT[0]
        if fn is None:  # a process's first projection compiles (or loads) the kernels
            fn = _PROJECT[0] = path_kernels.compiled()["project"]
        has = s_hint is not None
        h = float(s_hint) if has else 0.0  # type: ignore[arg-type]
        if fn is path_kernels.project:  # the JIT is off: Python reads lists faster
            gs, gx, gy = self._gs, self._gx, self._gy
            return Projection(*fn(self._seg, self._s0, self._meta_t, gs, gx, gy, x, y, h, has))
        return Projection(
            *fn(
                self._segs,
                self._s0a,
                self._meta,
                self._gs,
                self._gx,
                self._gy,
                float(x),
                float(y),
                h,
                has,
            )
        )

    def local_coordinates(self, x: float, y: float) -> tuple[float, float]:
        """``(s, lateral)`` of a world point [m], by a global search."""
        p = self.project(x, y, None)
        return p.s, p.cte
