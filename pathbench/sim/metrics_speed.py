"""The metrics of speed, progress and time: speed error, completion and course time, the
speed step response (rise, overshoot, settling, steady-state error, throttle activity), and
the controller's compute time. :mod:`pathbench.sim.metrics` loads this module after
:mod:`pathbench.sim.metrics_lateral` (the declaration order is the column order).
"""

from __future__ import annotations

import math

import numpy as np

from pathbench.sim.metric_base import MetricContext, _rms, metric, settled_after
from pathbench.sim.trace import END_OF_COURSE, Trace


def rise_time_of(t: np.ndarray, frac: np.ndarray) -> float:
    """10–90 % rise time [s] of a response given as a fraction of its step (NaN: not reached)."""
    a, b = np.flatnonzero(frac >= 0.1), np.flatnonzero(frac >= 0.9)
    return float(t[b[0]] - t[a[0]]) if len(a) and len(b) else math.nan


def overshoot_of(frac: np.ndarray) -> float:
    """Peak overshoot [%] of a response given as the fraction of its step."""
    return float(max(0.0, (np.max(frac) - 1.0) * 100.0))


@metric("rms_speed_error", "m/s", "RMS of speed minus reference speed", group="longitudinal")
def _rms_speed_error(tr: Trace, ctx: MetricContext) -> float:
    return _rms(tr["v"] - tr["v_ref"])


@metric("completion", "-", "fraction of the course length reached (0..1)")
def _completion(tr: Trace, ctx: MetricContext) -> float:
    if not len(tr):
        return 0.0
    if tr.meta.get("reason") == END_OF_COURSE:
        return 1.0
    return float(min(max(np.max(tr["s"]) / ctx.path.length, 0.0), 1.0))


@metric(
    "course_time",
    "s",
    "time to reach the end of the course (NaN if the run did not)",
    group="progress",
)
def _course_time(tr: Trace, ctx: MetricContext) -> float:
    if not len(tr) or tr.meta.get("reason") != END_OF_COURSE:
        return math.nan
    return float(tr["t"][-1])


@metric("mean_speed", "m/s", "distance travelled over time taken", group="progress")
def _mean_speed(tr: Trace, ctx: MetricContext) -> float:
    if len(tr) < 2 or not tr["t"][-1] > 0:
        return math.nan
    return float(tr["dist"][-1] / tr["t"][-1])


def _step(tr: Trace) -> tuple[int, float, float] | None:
    """(index of the step, initial, final reference) if v_ref is one held step: constant,
    one jump, then held (a profile that varies otherwise, such as the curvature-limited
    one, has no step response)."""
    vr = tr["v_ref"]
    if len(vr) < 10:
        return None
    v0, v1 = float(vr[0]), float(vr[-1])
    if abs(v1 - v0) < 0.5:
        return None
    held = np.flatnonzero(np.abs(vr - v1) > 1e-9)
    i0 = int(held[-1]) + 1 if len(held) else 0
    if i0 >= len(vr) - 5 or np.any(np.abs(vr[:i0] - v0) > 1e-9):
        return None
    return i0, v0, v1


def _step_response(tr: Trace) -> tuple[np.ndarray, np.ndarray] | None:
    """(time, fraction of the step reached) from the step on, or None without a step."""
    st = _step(tr)
    if st is None:
        return None
    i0, v0, v1 = st
    return tr["t"][i0:], (tr["v"][i0:] - v0) / (v1 - v0)


@metric(
    "rise_time",
    "s",
    "speed step response: 10 % to 90 % rise time (NaN without a step)",
    group="longitudinal",
)
def _rise_time(tr: Trace, ctx: MetricContext) -> float:
    sr = _step_response(tr)
    if sr is None:
        return math.nan
    return rise_time_of(*sr)


@metric(
    "overshoot",
    "%",
    "speed step response: peak overshoot beyond the final reference",
    group="longitudinal",
)
def _overshoot(tr: Trace, ctx: MetricContext) -> float:
    sr = _step_response(tr)
    return math.nan if sr is None else overshoot_of(sr[1])


@metric(
    "settling_time",
    "s",
    "speed step response: time from the step until |v − v_ref| stays "
    "within 2 % of the step (NaN if it never does)",
    group="longitudinal",
)
def _settling_time(tr: Trace, ctx: MetricContext) -> float:
    sr = _step_response(tr)
    if sr is None:
        return math.nan
    t, frac = sr
    return settled_after(t, np.abs(frac - 1.0) > 0.02)


@metric(
    "ss_speed_error",
    "m/s",
    "speed step response: mean v − v_ref over the last 10 % (at least 1 s) after the step",
    group="longitudinal",
)
def _ss_speed_error(tr: Trace, ctx: MetricContext) -> float:
    st = _step(tr)
    if st is None:
        return math.nan
    i0, _, v1 = st
    t = tr["t"]
    span = max(0.1 * (t[-1] - t[i0]), 1.0)
    mask = t >= t[-1] - span
    return float(np.mean(tr["v"][mask] - v1))


@metric(
    "throttle_activity",
    "-",
    "RMS change of the throttle command per control step",
    group="longitudinal",
)
def _throttle_activity(tr: Trace, ctx: MetricContext) -> float:
    return _rms(np.diff(tr["throttle"])) if len(tr) > 1 else math.nan


@metric(
    "ctrl_ms_mean",
    "ms",
    "mean wall time of one tracker call over the run's calls after "
    "the first (the warm-up, in ctrl_ms_first); NaN with one call",
    group="timing",
)
def _ctrl_mean(tr: Trace, ctx: MetricContext) -> float:
    return float(np.mean(tr["ctrl_ms"][1:])) if len(tr) > 1 else math.nan


@metric(
    "ctrl_ms_p99",
    "ms",
    "99th percentile wall time of one tracker call over the run's "
    "calls after the first (as ctrl_ms_mean)",
    group="timing",
)
def _ctrl_p99(tr: Trace, ctx: MetricContext) -> float:
    return float(np.percentile(tr["ctrl_ms"][1:], 99)) if len(tr) > 1 else math.nan


@metric(
    "ctrl_ms_first",
    "ms",
    "wall time of the run's first tracker call (the warm-up: "
    "caches filled, e.g. LQR's first Riccati solution)",
    group="timing",
)
def _ctrl_first(tr: Trace, ctx: MetricContext) -> float:
    return float(tr["ctrl_ms"][0]) if len(tr) else math.nan


@metric("sim_time", "s", "simulated time until the run ended", group="timing")
def _sim_time(tr: Trace, ctx: MetricContext) -> float:
    return float(tr["t"][-1]) if len(tr) else 0.0
