"""Declaring metrics: :class:`MetricContext`, :class:`Metric`, the registry :data:`METRICS`,
the groups and the :func:`metric` decorator, and the helpers several metrics share.

The metrics themselves are declared in :mod:`pathbench.sim.metrics_lateral` and
:mod:`pathbench.sim.metrics_speed`; import :mod:`pathbench.sim.metrics` (which loads both, in
declaration order) to see them all.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from pathbench.core.registry import Registry
from pathbench.model.path import Path
from pathbench.sim.trace import Trace


@dataclass(frozen=True)
class MetricContext:
    """What metrics may need besides the trace.

    Attributes
    ----------
    path : Path
        The course geometry.
    settle_band : float
        Band [m] within which |cte| must stay for ``settle_distance``.
    ss_fraction : float
        Final fraction of the path used for the steady-state window.
    ss_end_margin : float
        Metres before the end excluded from that window (trackers looking ahead
        see the path end and the straight extension beyond it).
    lane_half_width : float
        |cte| [m] beyond which the car counts as out of its lane.
    reversal_gap : float
        Smallest road-wheel angle change [rad] that counts as a steering reversal
        (0.125° ≈ 2° at the steering wheel with a 16:1 ratio).
    recovery_hold : float
        Time [s] |cte| must stay within the settle band for a recovery to count.
    """

    path: Path
    settle_band: float = 0.1
    ss_fraction: float = 0.25
    ss_end_margin: float = 10.0
    lane_half_width: float = 0.5
    reversal_gap: float = math.radians(0.125)
    recovery_hold: float = 2.0


@dataclass(frozen=True)
class Metric:
    """A declared metric.

    Attributes
    ----------
    name, unit, description : str
    fn : callable
        ``fn(trace, ctx) -> float``.
    group : str
        One of :data:`GROUPS`.
    resolution : float
        The smallest difference of two values that means anything, in the metric's unit:
        every ranking ties two values closer than it, whatever their ratio
        (:func:`pathbench.studies.verdicts.judge`). 0: only the relative margin applies.
    """

    name: str
    unit: str
    description: str
    fn: Callable[[Trace, MetricContext], float]
    group: str = "accuracy"
    resolution: float = 0.0


METRICS: Registry[Metric] = Registry("metric")

#: what a metric measures; report tables select metrics by group, not by name
GROUPS = (
    "accuracy",
    "recovery",
    "comfort",
    "effort",
    "localisation",
    "longitudinal",
    "timing",
    "progress",
)


def metric(
    name: str, unit: str, description: str, group: str = "accuracy", *, resolution: float = 0.0
) -> Callable[[Callable], Callable]:
    """Declare a metric computed by the decorated ``fn(trace, ctx) -> float``; ``group``
    is one of :data:`GROUPS`, ``resolution`` the smallest meaningful difference [unit]
    (:class:`Metric`)."""
    if group not in GROUPS:
        raise ValueError(f"metric {name}: group must be one of {GROUPS}, got {group!r}")
    if not resolution >= 0:
        raise ValueError(f"metric {name}: resolution must be >= 0, got {resolution!r}")

    def deco(fn: Callable[[Trace, MetricContext], float]) -> Callable:
        METRICS.register(name)(Metric(name, unit, description, fn, group, float(resolution)))
        return fn

    return deco


def names_in(group: str) -> list[str]:
    """Names of the metrics of ``group``, in declaration order."""
    return [n for n, m in METRICS.items() if m.group == group]


def _rms(a: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(a)))) if len(a) else math.nan


def settled_after(x: np.ndarray, outside: np.ndarray) -> float:
    """How far along ``x`` (time or distance, from ``x[0]``) the last sample ``outside``
    a band lies, i.e. where the signal enters the band for good; 0 if it never leaves,
    NaN if it ends outside."""
    if not len(outside) or outside[-1]:
        return math.nan
    idx = np.flatnonzero(outside)
    return float(x[idx[-1] + 1] - x[0]) if len(idx) else 0.0
