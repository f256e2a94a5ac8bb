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
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from pathbench.config import ParamError, require
from pathbench.registry import Registry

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
        v0_kmh: float = field(default=0.0, metadata={"doc": "speed before the step [km/h]"})
        t_step: float = field(default=1.0, metadata={"doc": "time of the step [s]"})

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
        ramp_s: float = field(default=10.0, metadata={"doc": "duration of each ramp [s]"})
        hold_s: float = field(default=20.0, metadata={"doc": "time at the target speed [s]"})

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

    amplitude_kmh: float = field(default=5.0, metadata={"doc": "amplitude [km/h]"})
    period_s: float = field(default=20.0, metadata={"doc": "period [s]"})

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


def make_profile(name: str, params: dict[str, Any], v: float) -> Profile:
    """The profile ``name`` with ``params`` around target speed ``v`` [m/s]."""
    cls = PROFILES.get(name)
    return cls.build(v, cls.Params(**params))
