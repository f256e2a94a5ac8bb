"""Reference paths parameterised by arc length.

A :class:`Path` is a chain of segments joined with continuous heading:

* ``line`` — a straight segment (exact),
* ``arc`` — a circular arc of constant curvature (exact),
* ``cubic`` — one piece of a cubic spline through waypoints, re-parameterised so
  that its parameter is arc length to within ~1e-9 relative.

Analytic courses (straight, circle, U-turn, figure-eight) are built from lines and
arcs, so their cross-track error, heading and curvature are exact to rounding;
waypoint courses use the spline.

Conventions (used everywhere in pathbench):

* ``s`` — arc length along the path [m]; before the start and after the end an open
  path continues along its end tangents, so ``s < 0`` and ``s > length`` are valid. A
  *closed* path (it ends where it started, with the same heading: a circle, a loop, a
  periodic spline through a closed track) is periodic instead: ``s`` beyond either end is
  taken modulo ``length``, and projection walks across the seam, so ``s`` keeps growing
  through it. A closed path driven for several laps (:meth:`Path.repeat`) is one path
  ``laps × lap_length`` long, so every ``s``-based figure runs on without a jump.
* track widths (optional, :meth:`Path.widths`) — the distances [m] from the centre line to
  the left and right edges at ``s``, for courses read from track files.
* ``lateral`` / cross-track error — signed distance [m], **positive to the left**
  of the direction of travel.
* heading — direction of the tangent [rad], counter-clockwise from +x.
* curvature — ``dθ/ds`` [1/m], positive for left turns.

The API follows HighwayEnv's lane abstraction: :meth:`Path.position` maps
``(s, lateral)`` to ``(x, y)`` and :meth:`Path.local_coordinates` maps back.
:meth:`Path.project` is the hot-loop variant: it starts from a hint and walks only
the segments near it (O(1) per call), falling back to a global search when the hint
is missing or lost.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from pathbench.model import path_kernels
from pathbench.model.projection import _ARC, _CUBIC, _LINE, Projecting, Projection, wrap_angle

__all__ = ["Path", "Projection", "WaypointError", "wrap_angle"]

# Gauss–Legendre nodes/weights on [0, 1] (5 points: exact for degree-9 polynomials)
_GL_X, _GL_W = np.polynomial.legendre.leggauss(5)
_GL_X = 0.5 * (_GL_X + 1.0)
_GL_W = 0.5 * _GL_W


class WaypointError(ValueError):
    """A waypoint list that makes no path; ``index`` is the offending waypoint (0-based,
    in the caller's list), for messages that name the row of a file."""

    def __init__(self, message: str, index: int) -> None:
        super().__init__(f"waypoint {index}: {message}")
        self.reason = message
        self.index = index


def _check_turns(xs: np.ndarray, ys: np.ndarray, idx: np.ndarray, closed: bool) -> None:
    """Refuse a polyline that turns back on itself (> 90° between consecutive chords): a
    point out of order or a spacing glitch, not a bend a car can drive."""
    px, py = (np.append(xs, xs[0]), np.append(ys, ys[0])) if closed else (xs, ys)
    dx, dy = np.diff(px), np.diff(py)
    dots = dx[:-1] * dx[1:] + dy[:-1] * dy[1:]
    back = np.nonzero(dots < 0.0)[0]
    if len(back):
        j = int(back[0]) + 1
        raise WaypointError(
            "the path turns back on itself at this point (more than 90° "
            "between the segments to and from it: a point out of order?)",
            int(idx[j % len(idx)]),
        )


def _check_curvature(spl: object, knots: np.ndarray, idx: np.ndarray, limit: float) -> None:
    """Refuse a spline whose |curvature| exceeds ``limit`` [1/m] anywhere (8 samples per
    piece): uneven spacing makes a cubic spline overshoot and curl."""
    u = (knots[:-1, None] + np.diff(knots)[:, None] * np.linspace(0, 1, 8)[None, :]).ravel()
    d1, d2 = spl(u, 1), spl(u, 2)  # type: ignore[operator]
    v2 = d1[:, 0] ** 2 + d1[:, 1] ** 2
    k = np.abs(d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]) / (v2 * np.sqrt(v2))
    j = int(np.argmax(k))
    if k[j] > limit:
        raise WaypointError(
            f"curvature {k[j]:.3g} 1/m (radius {1 / k[j]:.3g} m) beyond the "
            f"limit {limit:g} 1/m: uneven spacing or a glitch in the points?",
            int(idx[j // 8]),
        )


class Path(Projecting):
    """A planar reference path parameterised by arc length.

    Build one with :meth:`from_segments` (lines and arcs) or
    :meth:`from_waypoints` (cubic spline); the constructor is internal.

    Parameters
    ----------
    segments
        Internal segment records (see the ``from_*`` builders).
    window
        How far [m] :meth:`project` may move from its hint before it declares the
        hint lost and searches the whole path.
    """

    def __init__(
        self,
        segments: list[tuple],
        *,
        window: float = 25.0,
        widths: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
        lap_length: float | None = None,
    ) -> None:
        if not segments:
            raise ValueError("a path needs at least one segment")
        self._seg = segments
        self._s0 = [seg[1] for seg in segments]
        # the same records as one array, for the compiled kernels (path_kernels)
        self._segs = np.zeros((len(segments), path_kernels.N_COLS))
        for i, seg in enumerate(segments):
            self._segs[i, : len(seg)] = seg
        self._s0a = np.array(self._s0, dtype=float)
        last = segments[-1]
        self.length: float = last[1] + last[2]
        self.window = float(window)
        ex, ey, eth, _ = self._eval_seg(len(segments) - 1, last[2])
        sx, sy, sth, _ = self._eval_seg(0, 0.0)
        self._start = (sx, sy, sth)
        self._end = (ex, ey, eth)
        #: ends where it started with the same heading: periodic in ``s``
        self.closed: bool = (
            math.hypot(ex - sx, ey - sy) < 1e-6 and abs(wrap_angle(eth - sth)) < 1e-6
        )
        #: length of one lap [m] (``length`` unless built by :meth:`repeat`)
        self.lap_length: float = float(lap_length or self.length)
        self._meta_t = (
            self.length,
            float(self.closed),
            self.window,
            self.lap_length,
            sx,
            sy,
            sth,
            ex,
            ey,
            eth,
        )
        self._meta = np.array(self._meta_t)
        self.laps: int = max(1, round(self.length / self.lap_length))
        self._widths = widths
        # dense samples of one lap for the global search (and, tiled, the preview)
        n = max(2, int(math.ceil(self.lap_length / 0.25)) + 1)
        ss = np.linspace(0.0, self.lap_length, n)
        pts = np.array([self.evaluate(float(s)) for s in ss])
        self._gs = ss
        self._gx = pts[:, 0].copy()
        self._gy = pts[:, 1].copy()
        self._gk = pts[:, 3].copy()

    # ------------------------------------------------------------------ builders
    @classmethod
    def from_segments(
        cls,
        pieces: Sequence[tuple],
        start: tuple[float, float, float] = (0.0, 0.0, 0.0),
        **kwargs: float,
    ) -> Path:
        """A path of tangent-continuous lines and arcs.

        Parameters
        ----------
        pieces
            ``("line", length)`` or ``("arc", length, curvature)`` tuples; lengths
            in m (> 0), curvature in 1/m (non-zero; positive turns left).
        start
            Start pose ``(x [m], y [m], heading [rad])``.

        Returns
        -------
        Path
            Parameterised by arc length ``s`` [m] from the start.

        Examples
        --------
        A 10 m straight, then a quarter circle of radius 20 m to the left:

        >>> import math
        >>> from pathbench.model.path import Path
        >>> p = Path.from_segments([("line", 10.0), ("arc", 10 * math.pi, 1 / 20)])
        >>> round(p.length, 3)
        41.416
        >>> x, y, heading, kappa = p.evaluate(p.length)
        >>> round(x, 6), round(y, 6), round(math.degrees(heading), 6), kappa
        (30.0, 20.0, 90.0, 0.05)
        >>> pr = p.project(5.0, 1.0)  # 1 m left of the straight
        >>> round(pr.s, 3), round(pr.cte, 3)
        (5.0, 1.0)
        """
        x, y, th = (float(v) for v in start)
        s = 0.0
        segs: list[tuple] = []
        for piece in pieces:
            kind = piece[0]
            length = float(piece[1])
            if not length > 0:
                raise ValueError(f"segment length must be > 0, got {length}")
            if kind == "line":
                segs.append((_LINE, s, length, x, y, th))
                x += length * math.cos(th)
                y += length * math.sin(th)
            elif kind == "arc":
                k = float(piece[2])
                if k == 0.0:
                    raise ValueError("arc curvature must be non-zero (use a line)")
                segs.append((_ARC, s, length, x, y, th, k))
                th1 = th + k * length
                x += (math.sin(th1) - math.sin(th)) / k
                y -= (math.cos(th1) - math.cos(th)) / k
                th = th1
            else:
                raise ValueError(f"unknown segment kind {kind!r} (line, arc)")
            s += length
        return cls(segs, **kwargs)

    @classmethod
    def from_waypoints(
        cls,
        x: Sequence[float],
        y: Sequence[float],
        *,
        closed: bool | None = None,
        widths: tuple[Sequence[float], Sequence[float]] | None = None,
        max_curvature: float = 1.0,
        **kwargs: float,
    ) -> Path:
        """A C² cubic spline through waypoints, parameterised by arc length.

        Parameters
        ----------
        x, y
            Waypoint coordinates [m], in driving order, at least 3 distinct points.
        closed
            Join the last point to the first with a periodic spline. ``None`` (the
            default) closes the path if the first and last waypoints are within 1 cm.
        widths
            ``(left, right)``: distance [m] from each waypoint to the left and right
            track edges (≥ 0), interpolated linearly in ``s``; see :meth:`widths`.
        max_curvature
            Largest |curvature| [1/m] accepted (1 m radius by default): beyond it the
            spline is taken to have met a spacing glitch, not a bend.

        Raises
        ------
        WaypointError
            Fewer than 3 distinct points, a non-finite value, a repeated point, a turn back
            on itself, or curvature beyond ``max_curvature``; ``index`` names the waypoint.

        Returns
        -------
        Path
            Parameterised by arc length ``s`` [m] from the first waypoint.

        Notes
        -----
        The spline is first fitted on chord length, then re-fitted three times on
        the arc length of its own pieces (5-point Gauss–Legendre quadrature), so
        the parameter equals arc length to ~1e-9 relative for smooth inputs.

        Examples
        --------
        Twelve points on a circle of radius 10 m, closed (the first point repeated): the
        spline's length is the circle's to 0.1 %, its curvature within 2 %.

        >>> import numpy as np
        >>> from pathbench.model.path import Path
        >>> t = np.linspace(0, 2 * np.pi, 13)
        >>> p = Path.from_waypoints(10 * np.cos(t), 10 * np.sin(t))
        >>> p.closed, round(p.length / (2 * np.pi * 10), 3), round(p.curvature(5.0), 2)
        (True, 1.0, 0.1)
        """
        from scipy.interpolate import CubicSpline  # deferred: a slow import

        xs = np.asarray(x, dtype=float)
        ys = np.asarray(y, dtype=float)
        if xs.ndim != 1 or xs.shape != ys.shape:
            raise ValueError("x and y must be 1-D arrays of the same length")
        bad = np.nonzero(~(np.isfinite(xs) & np.isfinite(ys)))[0]
        if len(bad):
            raise WaypointError("waypoints must be finite", int(bad[0]))
        idx = np.arange(len(xs))
        if len(xs) and closed is not False:  # a repeated first point closes the track
            gap = math.hypot(xs[-1] - xs[0], ys[-1] - ys[0])
            if closed is None:
                closed = len(xs) > 3 and gap < 0.01
            if closed and gap < 0.01:
                xs, ys, idx = xs[:-1], ys[:-1], idx[:-1]
        closed = bool(closed)
        same = np.nonzero(np.hypot(np.diff(xs), np.diff(ys)) <= 1e-9)[0]
        if len(same):
            raise WaypointError("the same point as the one before", int(idx[same[0] + 1]))
        if len(xs) < 3:
            raise WaypointError("need at least 3 distinct waypoints", len(xs))
        _check_turns(xs, ys, idx, closed)
        wl = wr = None
        if widths is not None:
            wl, wr = (np.asarray(w, dtype=float)[idx] for w in widths)
            neg = np.nonzero(~(np.isfinite(wl) & np.isfinite(wr) & (wl >= 0) & (wr >= 0)))[0]
            if len(neg):
                raise WaypointError("track widths must be finite and ≥ 0", int(idx[neg[0]]))
        if closed:
            xs, ys, idx = np.append(xs, xs[0]), np.append(ys, ys[0]), np.append(idx, idx[0])
            if wl is not None and wr is not None:
                wl, wr = np.append(wl, wl[0]), np.append(wr, wr[0])
        pts = np.column_stack([xs, ys])
        knots = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(xs), np.diff(ys)))])
        bc = "periodic" if closed else "not-a-knot"
        for _ in range(4):
            spl = CubicSpline(knots, pts, bc_type=bc)
            h = np.diff(knots)
            # arc length of each piece by Gauss–Legendre quadrature on |r'(u)|
            u = knots[:-1, None] + h[:, None] * _GL_X[None, :]
            d = spl(u, 1)
            speed = np.hypot(d[..., 0], d[..., 1])
            lengths = h * (speed @ _GL_W)
            knots = np.concatenate([[0.0], np.cumsum(lengths)])
        spl = CubicSpline(knots, pts, bc_type=bc)
        _check_curvature(spl, knots, idx, max_curvature)
        c = spl.c  # shape (4, n-1, 2), highest power first
        segs = [
            (
                _CUBIC,
                float(knots[i]),
                float(knots[i + 1] - knots[i]),
                *(float(c[p, i, 0]) for p in (3, 2, 1, 0)),
                *(float(c[p, i, 1]) for p in (3, 2, 1, 0)),
            )
            for i in range(len(knots) - 1)
        ]
        w = None if wl is None or wr is None else (knots, wl, wr)
        return cls(segs, widths=w, **kwargs)

    def repeat(self, laps: int) -> Path:
        """This closed path driven ``laps`` times: one path of ``laps × length`` [m] whose
        ``lap_length`` is this path's length (``s`` runs on through every seam).

        Raises
        ------
        ValueError
            The path is not closed, or ``laps`` is not a whole number ≥ 1.
        """
        if laps != int(laps) or laps < 1:
            raise ValueError(f"laps must be a whole number ≥ 1, got {laps}")
        if not self.closed:
            raise ValueError("only a closed path (it ends where it starts) has laps")
        one = self.length
        segs = [(seg[0], seg[1] + k * one, *seg[2:]) for k in range(int(laps)) for seg in self._seg]
        return Path(segs, window=self.window, widths=self._widths, lap_length=self.lap_length)

    # ------------------------------------------------------------- evaluation
    def _eval_seg(self, i: int, u: float) -> tuple[float, float, float, float]:
        return path_kernels.eval_seg(self._seg, i, u)

    def evaluate(self, s: float) -> tuple[float, float, float, float]:
        """``(x [m], y [m], heading [rad], curvature [1/m])`` at arc length ``s``.

        Outside ``[0, length]`` an open path continues straight along its end tangent; a
        closed one is periodic.
        """
        if path_kernels.is_compiled():
            return path_kernels.compiled()["evaluate"](self._segs, self._s0a, self._meta, float(s))
        return path_kernels.evaluate(self._seg, self._s0, self._meta_t, s)

    def position(self, s: float, lateral: float = 0.0) -> tuple[float, float]:
        """World position [m] of the point at arc length ``s`` and ``lateral`` offset (left +)."""
        x, y, th, _ = self.evaluate(s)
        return x - lateral * math.sin(th), y + lateral * math.cos(th)

    def kernel_arrays(self) -> tuple[np.ndarray, ...]:
        """``(segs, s0, meta, gs, gx, gy, gk)``: what the compiled kernels read
        (:mod:`pathbench.model.path_kernels`)."""
        return (self._segs, self._s0a, self._meta, self._gs, self._gx, self._gy, self._gk)

    def python_arrays(self) -> tuple[Any, ...]:
        """The same for the kernels' Python source: the records as lists and tuples."""
        return (self._seg, self._s0, self._meta_t, self._gs, self._gx, self._gy, self._gk)

    def curvature_preview(self, s: np.ndarray) -> np.ndarray:
        """Curvature [1/m] at many arc lengths at once, interpolated from 0.25 m samples.

        For look-ahead (e.g. an MPC's preview, which calls
        :func:`pathbench.model.path_kernels.preview` itself); 0 beyond the ends of an open
        path, periodic on a closed one. Exact on arcs and lines, smeared over one sample at
        a curvature step.
        """
        q = np.ascontiguousarray(s, dtype=float).ravel()
        out = np.empty_like(q)
        path_kernels.compiled()["curvatures"](self._gs, self._gk, self._meta, q, out)
        return out.reshape(np.shape(s))

    def widths(self, s: float | np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        """``(left, right)``: distances [m] from the centre line to the left and right track
        edges at ``s`` (linear between waypoints; held beyond the ends of an open path,
        periodic on a closed one), or ``None`` for a course without widths."""
        if self._widths is None:
            return None
        ks, wl, wr = self._widths
        period = ks[-1] if self.closed else None
        return (np.interp(s, ks, wl, period=period), np.interp(s, ks, wr, period=period))

    @property
    def has_widths(self) -> bool:
        """Whether the course carries its track edges (:meth:`widths`)."""
        return self._widths is not None

    def heading(self, s: float) -> float:
        """Tangent heading at ``s`` [rad]."""
        return self.evaluate(s)[2]

    def curvature(self, s: float) -> float:
        """Curvature at ``s`` [1/m] (positive turning left)."""
        return self.evaluate(s)[3]

    # ------------------------------------------------------------------ misc
    def sample(self, ds: float = 0.5, *, one_lap: bool = False) -> dict[str, np.ndarray]:
        """Arrays ``s, x, y, heading, curvature`` every ``ds`` metres (for plots); with
        ``one_lap``, only the first lap of a path of several."""
        end = self.lap_length if one_lap else self.length
        n = max(2, int(math.ceil(end / ds)) + 1)
        ss = np.linspace(0.0, end, n)
        vals = np.array([self.evaluate(float(s)) for s in ss])
        return {
            "s": ss,
            "x": vals[:, 0],
            "y": vals[:, 1],
            "heading": vals[:, 2],
            "curvature": vals[:, 3],
        }

    @property
    def start_pose(self) -> tuple[float, float, float]:
        """``(x [m], y [m], heading [rad])`` at ``s = 0``."""
        return self._start

    def __repr__(self) -> str:
        laps = f", laps={self.laps}" if self.laps > 1 else ""
        return f"Path(length={self.length:.2f} m, segments={len(self._seg)}{laps})"
