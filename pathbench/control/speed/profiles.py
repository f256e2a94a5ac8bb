"""Reference speed profiles ``v_ref(t)``.

Each profile is built from the job's target speed ``V`` (the campaign's
``speeds_kmh`` axis) and its own parameters (speeds in km/h and times in s at
this edge; the returned callable gives m/s):

``constant``  ``V``
``step``      ``v0`` until ``t_step``, then ``V`` (``v0 = 0``: a standing start)
``trapezium`` ramp from 0 to ``V`` over ``ramp_s``, hold ``hold_s``, ramp down to 0
              over ``ramp_s``, then 0 (the paper's reference on the real car)
``square``    ``V ± amplitude``, switching every half ``period_s`` (identification)
``sine``      ``V + amplitude·sin(2π t / period_s)``
``curvature`` by distance along the path: ``V`` as a cap, limited by the path's curvature
              (lateral acceleration ``a_lat_max``) and by acceleration and braking limits
              (:class:`Curvature`)

A profile whose class sets ``by_distance = True`` is a function of the arc length ``s`` [m]
reached along the path instead of time, and is built with the path.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pathbench.core.config import ParamError, require
from pathbench.core.registry import Registry

PROFILES: Registry[Any] = Registry("speed profile")
KMH = 1.0 / 3.6

Profile = Callable[[float], float]


@PROFILES.register("constant")
class Constant:
    """Constant reference speed."""

    @dataclass(frozen=True)
    class Params:
        pass

    @staticmethod
    def build(v: float, p: Params) -> Profile:
        return lambda t: v


@PROFILES.register("step")
class Step:
    """A step from ``v0_kmh`` to the target speed at ``t_step``."""

    @dataclass(frozen=True)
    class Params:
        v0_kmh: float = field(
            default=0.0, metadata={"doc": "speed before the step", "unit": "km/h"}
        )
        t_step: float = field(default=1.0, metadata={"doc": "time of the step", "unit": "s"})

        def __post_init__(self) -> None:
            require(self, non_negative=("v0_kmh", "t_step"))

    @staticmethod
    def build(v: float, p: Params) -> Profile:
        v0, ts = p.v0_kmh * KMH, p.t_step
        return lambda t: v if t >= ts else v0


@PROFILES.register("trapezium")
class Trapezium:
    """Ramp up, hold, ramp down to a stop."""

    @dataclass(frozen=True)
    class Params:
        ramp_s: float = field(default=10.0, metadata={"doc": "duration of each ramp", "unit": "s"})
        hold_s: float = field(
            default=20.0, metadata={"doc": "time at the target speed", "unit": "s"}
        )

        def __post_init__(self) -> None:
            require(self, positive=("ramp_s",), non_negative=("hold_s",))

    @staticmethod
    def build(v: float, p: Params) -> Profile:
        r, h = p.ramp_s, p.hold_s

        def f(t: float) -> float:
            if t < r:
                return v * t / r
            if t < r + h:
                return v
            if t < 2 * r + h:
                return v * (2 * r + h - t) / r
            return 0.0

        return f


@dataclass(frozen=True)
class WaveParams:
    """Parameters of the square and sine profiles."""

    amplitude_kmh: float = field(default=5.0, metadata={"doc": "amplitude", "unit": "km/h"})
    period_s: float = field(default=20.0, metadata={"doc": "period", "unit": "s"})

    def __post_init__(self) -> None:
        require(self, positive=("period_s",), non_negative=("amplitude_kmh",))


@PROFILES.register("square")
class Square:
    """Square wave around the target speed."""

    Params = WaveParams

    @staticmethod
    def build(v: float, p: WaveParams) -> Profile:
        a, per = p.amplitude_kmh * KMH, p.period_s
        if a > v:
            raise ParamError("amplitude_kmh", "must not exceed the target speed")
        return lambda t: v + (a if (t % per) < 0.5 * per else -a)


@PROFILES.register("sine")
class Sine:
    """Sine wave around the target speed."""

    Params = WaveParams

    @staticmethod
    def build(v: float, p: WaveParams) -> Profile:
        a, w = p.amplitude_kmh * KMH, 2.0 * math.pi / p.period_s
        if a > v:
            raise ParamError("amplitude_kmh", "must not exceed the target speed")
        return lambda t: v + a * math.sin(w * t)


def table_speed(grid: Any, vals: Any, h: float, x: float) -> float:
    """The speed at ``x`` of a table on the uniform grid ``grid`` (step ``h``): linear
    between its points, its first value before it and its last after it (compilable)."""
    if x <= 0.0:
        return vals[0]
    last = len(grid) - 1
    i = int(x / h)
    if i >= last:
        return vals[last]
    w = (x - grid[i]) / h
    return vals[i] + w * (vals[i + 1] - vals[i])


@PROFILES.register("curvature")
class Curvature:
    """Speed limited by curvature and by acceleration and braking, by distance.

    The standard forward–backward pass over ``v²`` on a grid of ``ds`` along the path:
    the lateral limit ``v ≤ √(a_lat_max / |κ(s)|)`` capped at the target speed ``V``, then
    forward ``v²[i+1] ≤ v²[i] + 2 a_accel_max ds`` and backward
    ``v²[i] ≤ v²[i+1] + 2 a_brake_max ds``; the reference at ``s`` is the linear
    interpolation. A course is entered at the profile's first value (a rolling start) and
    left at its last: no stop at the end.
    """

    by_distance = True

    @dataclass(frozen=True)
    class Params:
        a_lat_max: float = field(
            default=3.0, metadata={"doc": "lateral acceleration limit", "unit": "m/s^2"}
        )
        a_accel_max: float = field(
            default=1.5, metadata={"doc": "acceleration limit", "unit": "m/s^2"}
        )
        a_brake_max: float = field(default=3.0, metadata={"doc": "braking limit", "unit": "m/s^2"})
        ds: float = field(default=0.5, metadata={"doc": "grid step along the path", "unit": "m"})

        def __post_init__(self) -> None:
            require(self, positive=("a_lat_max", "a_accel_max", "a_brake_max", "ds"))

    @staticmethod
    def speeds(v: float, p: Params, path: Any) -> tuple[Any, Any]:
        """``(s [m], v [m/s])`` on the grid: the forward–backward pass."""
        n = max(int(math.ceil(path.length / p.ds)), 1)
        s = np.linspace(0.0, path.length, n + 1)
        kappa = np.abs(np.array([path.evaluate(float(x))[3] for x in s]))
        with np.errstate(divide="ignore"):
            lim = np.where(kappa > 1e-12, np.sqrt(p.a_lat_max / kappa), np.inf)
        vv = np.minimum(lim, v)
        h = s[1] - s[0]
        for i in range(n):  # acceleration limit
            vv[i + 1] = min(vv[i + 1], math.sqrt(vv[i] ** 2 + 2 * p.a_accel_max * h))
        for i in range(n - 1, -1, -1):  # braking limit
            vv[i] = min(vv[i], math.sqrt(vv[i + 1] ** 2 + 2 * p.a_brake_max * h))
        return s, vv

    @staticmethod
    def build(v: float, p: Params, path: Any = None) -> Profile:
        if path is None:
            raise ParamError("speed_profile", "the curvature profile needs the course")
        s, vv = Curvature.speeds(v, p, path)
        grid, vals, h = s.tolist(), vv.tolist(), float(s[1] - s[0])

        def f(x: float) -> float:
            return table_speed(grid, vals, h, x)

        f.by_distance = True  # type: ignore[attr-defined]
        #: the table, for the compiled loop (which calls table_speed compiled); ``table_of``
        #: tells a wrapper that copied the attributes from the function itself
        f.table = (s.copy(), vv.copy(), h)  # type: ignore[attr-defined]
        f.table_of = f  # type: ignore[attr-defined]
        # the time the profile takes over the course, segment by segment (v linear in s)
        seg = np.maximum(0.5 * (vv[1:] + vv[:-1]), 1e-3)
        f.duration = float(np.sum(np.diff(s) / seg))  # type: ignore[attr-defined]
        return f


def make_profile(name: str, params: dict[str, Any], v: float, path: Any = None) -> Profile:
    """The profile ``name`` with ``params`` around target speed ``v`` [m/s] (``path``: the
    course's, for a profile by distance)."""
    cls = PROFILES.get(name)
    if getattr(cls, "by_distance", False):
        return cls.build(v, cls.Params(**params), path)
    return cls.build(v, cls.Params(**params))
