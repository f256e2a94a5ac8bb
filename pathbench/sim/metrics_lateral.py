"""The metrics of the path tracking: accuracy (cross-track and heading error, the lane),
recovery from an initial offset, comfort (lateral acceleration and jerk), steering effort and
localisation. Declared in this order; :mod:`pathbench.sim.metrics` loads this module first.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from pathbench.sim.metric_base import MetricContext, _rms, metric, settled_after
from pathbench.sim.trace import Trace


def _rate(tr: Trace, col: str) -> np.ndarray:
    t = tr["t"]
    if len(t) < 2:
        return np.zeros(0)
    return np.diff(tr[col]) / np.diff(t)


#: the resolution of the cross-track errors: 1 mm, the tuning objective's accuracy floor (the
#: tuning cannot tell values below it apart) and far below any car's localisation (RTK GNSS
#: is good to ~1–2 cm); two trackers closer than it tie in every ranking
CTE_RESOLUTION = 1e-3


@metric("rms_cte", "m", "RMS cross-track error of the CG over the run", resolution=CTE_RESOLUTION)
def _rms_cte(tr: Trace, ctx: MetricContext) -> float:
    return _rms(tr["cte"])


@metric(
    "max_abs_cte",
    "m",
    "largest absolute cross-track error of the CG",
    resolution=CTE_RESOLUTION,
)
def _max_abs_cte(tr: Trace, ctx: MetricContext) -> float:
    return float(np.max(np.abs(tr["cte"]))) if len(tr) else math.nan


@metric(
    "mean_abs_cte",
    "m",
    "mean absolute cross-track error of the CG",
    resolution=CTE_RESOLUTION,
)
def _mean_abs_cte(tr: Trace, ctx: MetricContext) -> float:
    return float(np.mean(np.abs(tr["cte"]))) if len(tr) else math.nan


def steady_state_mask(tr: Trace, ctx: MetricContext) -> np.ndarray | None:
    """Samples in the final ``ss_fraction`` of the path (less ``ss_end_margin``), if its
    curvature is constant there.

    Returns ``None`` when the final stretch has varying curvature (no steady state)
    or the run did not reach it.
    """
    length = ctx.path.length
    s0 = length * (1.0 - ctx.ss_fraction)
    s1 = max(length - ctx.ss_end_margin, 0.5 * (s0 + length))
    ks = [ctx.path.curvature(s) for s in np.linspace(s0, length, 41)]
    if max(ks) - min(ks) > 1e-6 * (1.0 + abs(ks[0])):
        return None
    s = tr["s"]
    mask = (s >= s0) & (s <= s1)
    return mask if mask.sum() >= 5 else None


@metric(
    "ss_cte",
    "m",
    "mean signed cte over the last 25 % of the path (less its final 10 m) when the "
    "curvature is constant there (NaN otherwise); positive = left of the path",
)
def _ss_cte(tr: Trace, ctx: MetricContext) -> float:
    mask = steady_state_mask(tr, ctx)
    return math.nan if mask is None else float(np.mean(tr["cte"][mask]))


@metric("rms_heading_err", "rad", "RMS heading error (yaw minus path heading)", resolution=1e-3)
def _rms_heading(tr: Trace, ctx: MetricContext) -> float:
    return _rms(tr["heading_err"])


@metric(
    "settle_distance",
    "m",
    "distance travelled until |cte| enters the settle band (0.1 m) and stays in it; "
    "NaN if it never does",
)
def _settle_distance(tr: Trace, ctx: MetricContext) -> float:
    return settled_after(tr["dist"], np.abs(tr["cte"]) > ctx.settle_band)


#: |cte| [m] and |heading error| [rad] at the start below which a run is a tracking run
ON_PATH = 1e-3


@dataclass(frozen=True)
class Recovery:
    """How a recovery run (one that starts off the path) came back.

    Attributes
    ----------
    index : int | None
        Sample from which |cte| is within the settle band and stays there for
        ``recovery_hold`` (or to the end of the run); None if it never does.
    end : int
        End (exclusive) of the recovery window: ``recovery_hold`` after ``index``, or the
        end of the run.
    side : float
        +1 if the start displaces the car to the left of the path (offset, or heading
        error when there is no offset), −1 to the right.
    """

    index: int | None
    end: int
    side: float


def recovery_of(tr: Trace, ctx: MetricContext) -> Recovery | None:
    """The recovery of a run that starts off the path; None for a tracking run."""
    if len(tr) < 2:
        return None
    cte, t = tr["cte"], tr["t"]
    c0, h0 = float(cte[0]), float(tr["heading_err"][0])
    if abs(c0) <= ON_PATH and abs(h0) <= ON_PATH:
        return None
    side = math.copysign(1.0, c0 if abs(c0) > ON_PATH else h0)
    inside = np.abs(cte) <= ctx.settle_band
    # runs of consecutive samples inside the band: [starts[k], stops[k])
    edges = np.diff(np.concatenate([[0], inside.astype(np.int8), [0]]))
    starts, stops = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    # the whole hold must be seen: an entry too close to the end of the run to stay 2 s is
    # no recovery (it counted as one until issue 29's review: late "recoveries" of runs
    # that never settled, on the EKF, decided verdicts)
    for a, b in zip(starts, stops, strict=True):
        if t[b - 1] - t[a] >= ctx.recovery_hold - 1e-9:
            end = int(np.searchsorted(t, t[a] + ctx.recovery_hold, side="right"))
            return Recovery(int(a), min(end, len(t)), side)
    return Recovery(None, len(t), side)


def _recovery_metric(tr: Trace, ctx: MetricContext, fn: Callable[[Recovery], float]) -> float:
    rec = recovery_of(tr, ctx)
    return math.nan if rec is None else fn(rec)


@metric(
    "recovery_time",
    "s",
    "recovery runs: time until |cte| enters the settle band (0.1 m) "
    "and stays in it for 2 s; NaN for tracking runs and if it never does",
    group="recovery",
    resolution=0.02,  # one control period: the trace's sampling
)
def _recovery_time(tr: Trace, ctx: MetricContext) -> float:
    t = tr["t"]
    return _recovery_metric(
        tr, ctx, lambda r: math.nan if r.index is None else float(t[r.index] - t[0])
    )


@metric(
    "recovery_distance",
    "m",
    "recovery runs: distance travelled until |cte| enters the settle band and stays in it for 2 s",
    group="recovery",
    resolution=0.3,  # one control period's travel at 54 km/h: the trace's sampling
)
def _recovery_distance(tr: Trace, ctx: MetricContext) -> float:
    d = tr["dist"]
    return _recovery_metric(
        tr, ctx, lambda r: math.nan if r.index is None else float(d[r.index] - d[0])
    )


@metric(
    "recovery_overshoot",
    "m",
    "recovery runs: largest excursion past the path, to the side "
    "opposite the start, until 2 s after the recovery (0 if it never crosses)",
    group="recovery",
    resolution=CTE_RESOLUTION,
)
def _recovery_overshoot(tr: Trace, ctx: MetricContext) -> float:
    cte = tr["cte"]
    return _recovery_metric(tr, ctx, lambda r: float(max(0.0, np.max(-r.side * cte[: r.end]))))


@metric(
    "recovery_peak_steer_rate",
    "rad/s",
    "recovery runs: largest |rate| of the actual road-wheel angle until 2 s after the recovery",
    group="recovery",
)
def _recovery_peak_steer_rate(tr: Trace, ctx: MetricContext) -> float:
    rate = _rate(tr, "steer")
    return _recovery_metric(tr, ctx, lambda r: float(np.max(np.abs(rate[: max(r.end - 1, 1)]))))


@metric(
    "rms_steer_rate",
    "rad/s",
    "RMS rate of the actual road-wheel angle",
    group="effort",
    resolution=1e-3,  # the tuning objective's comfort floor
)
def _rms_steer_rate(tr: Trace, ctx: MetricContext) -> float:
    return _rms(_rate(tr, "steer"))


@metric("max_lat_accel", "m/s^2", "largest absolute lateral acceleration", group="comfort")
def _max_lat_accel(tr: Trace, ctx: MetricContext) -> float:
    return float(np.max(np.abs(tr["lat_accel"]))) if len(tr) else math.nan


@metric(
    "rms_lat_jerk",
    "m/s^3",
    "RMS lateral jerk (finite difference at the control rate)",
    group="comfort",
)
def _rms_lat_jerk(tr: Trace, ctx: MetricContext) -> float:
    return _rms(_rate(tr, "lat_accel"))


def _abs_percentile(a: np.ndarray, q: float) -> float:
    return float(np.percentile(np.abs(a), q)) if len(a) else math.nan


@metric(
    "lat_accel_p95",
    "m/s^2",
    "95th percentile of the absolute lateral acceleration",
    group="comfort",
)
def _lat_accel_p95(tr: Trace, ctx: MetricContext) -> float:
    return _abs_percentile(tr["lat_accel"], 95.0)


@metric("lat_jerk_p95", "m/s^3", "95th percentile of the absolute lateral jerk", group="comfort")
def _lat_jerk_p95(tr: Trace, ctx: MetricContext) -> float:
    return _abs_percentile(_rate(tr, "lat_accel"), 95.0)


def count_reversals(a: np.ndarray, gap: float) -> int:
    """Reversals of a signal: direction changes after a swing of at least ``gap``
    (the hysteresis count of steering reversal rate, after Macdonald & Hoffmann 1980)."""
    count = 0
    direction = 0
    lo = hi = ext = float(a[0]) if len(a) else 0.0
    for v in a.tolist():
        if direction == 0:
            lo, hi = min(lo, v), max(hi, v)
            if v - lo >= gap:
                direction, ext = 1, v
            elif hi - v >= gap:
                direction, ext = -1, v
        elif direction > 0:
            if v > ext:
                ext = v
            elif ext - v >= gap:
                count, direction, ext = count + 1, -1, v
        else:
            if v < ext:
                ext = v
            elif v - ext >= gap:
                count, direction, ext = count + 1, 1, v
    return count


@metric(
    "steer_reversal_rate",
    "1/min",
    "steering reversals per minute: road-wheel angle "
    "direction changes after a swing >= 0.125° (≈ 2° at the steering wheel)",
    group="effort",
)
def _steer_reversal_rate(tr: Trace, ctx: MetricContext) -> float:
    t, d = tr["t"], tr["steer"]
    if len(t) < 2 or not np.all(np.isfinite(d)):
        return math.nan
    return count_reversals(d, ctx.reversal_gap) / ((t[-1] - t[0]) / 60.0)


def iso2631_wd(f: np.ndarray) -> np.ndarray:
    """Gain of the ISO 2631-1 (1997) ``W_d`` weighting (horizontal acceleration) at
    frequencies ``f`` [Hz].

    ``W_d = H_h H_l H_t`` with band limits f1 = 0.4 Hz, f2 = 100 Hz (Q = 1/√2) and the
    acceleration–velocity transition f3 = f4 = 2 Hz, Q4 = 0.63 (ISO 2631-1 Annex A)::

        H_h = s² / (s² + ω1 s/Q1 + ω1²)        H_l = ω2² / (s² + ω2 s/Q1 + ω2²)
        H_t = (1 + s/ω3) / (1 + s/(Q4 ω4) + s²/ω4²)
    """
    w1, w2, w3, w4 = (2.0 * math.pi * fc for fc in (0.4, 100.0, 2.0, 2.0))
    q1, q4 = 1.0 / math.sqrt(2.0), 0.63
    s = 2j * math.pi * np.asarray(f, dtype=float)
    hh = s * s / (s * s + w1 / q1 * s + w1 * w1)
    hl = w2 * w2 / (s * s + w2 / q1 * s + w2 * w2)
    ht = (1.0 + s / w3) / (1.0 + s / (q4 * w4) + s * s / (w4 * w4))
    return np.abs(hh * hl * ht)


def uniform(t: np.ndarray, a: np.ndarray) -> tuple[np.ndarray, float]:
    """``a`` on a uniform time base (resampled linearly if ``t`` is not) and its step."""
    dt = np.diff(t)
    h = float(np.median(dt))
    if np.max(np.abs(dt - h)) <= 0.01 * h:
        return a, h
    grid = np.arange(t[0], t[-1] + 0.5 * h, h)
    return np.interp(grid, t, a), h


def weighted_rms(t: np.ndarray, a: np.ndarray) -> float:
    """ISO 2631-1 ``W_d``-weighted RMS of ``a`` sampled at times ``t``.

    The weighting is applied in the frequency domain with the exact analogue gain
    (a bilinear-transformed filter at a 50 Hz control rate is 9 % low at 8 Hz), to the
    signal followed by its mirror image, so the periodic extension has no jump.
    """
    a, h = uniform(t, a)
    x = np.concatenate([a, a[::-1]])
    spec = np.fft.rfft(x) * iso2631_wd(np.fft.rfftfreq(len(x), h))
    return _rms(np.fft.irfft(spec, n=len(x))[: len(a)])


@metric(
    "iso_wd_lat_accel",
    "m/s^2",
    "ISO 2631-1 W_d frequency-weighted RMS lateral "
    "acceleration (sway; steady cornering is weighted out)",
    group="comfort",
)
def _iso_wd(tr: Trace, ctx: MetricContext) -> float:
    t, a = tr["t"], tr["lat_accel"]
    if len(t) < 10 or not np.all(np.isfinite(a)):
        return math.nan
    return weighted_rms(t, a)


def lane_edges(tr: Trace, ctx: MetricContext) -> tuple[np.ndarray, np.ndarray]:
    """``(left, right)`` [m] at every sample: the distances from the centre line to the
    track edges where the course has widths (:meth:`Path.widths` at the sample's ``s``),
    else the fixed band ``±lane_half_width``."""
    band = np.full(len(tr), ctx.lane_half_width)
    return ctx.path.widths(tr["s"]) or (band, band)


@metric(
    "time_beyond_lane",
    "s",
    "time with the CG beyond the lane: the track edges where "
    "the course has widths, else |cte| beyond the half-width (0.5 m)",
)
def _time_beyond_lane(tr: Trace, ctx: MetricContext) -> float:
    t = tr["t"]
    if len(t) < 2:
        return 0.0
    left, right = lane_edges(tr, ctx)
    cte = tr["cte"][:-1]
    out = (cte > left[:-1]) | (cte < -right[:-1])
    return float(np.sum(np.diff(t)[out]))


@metric(
    "min_margin_to_edge",
    "m",
    "smallest distance from the CG to the nearer lane edge "
    "(the track edges where the course has widths, else the 0.5 m band); negative: "
    "beyond it",
)
def _min_margin_to_edge(tr: Trace, ctx: MetricContext) -> float:
    if not len(tr):
        return math.nan
    left, right = lane_edges(tr, ctx)
    cte = tr["cte"]
    return float(np.min(np.minimum(left - cte, right + cte)))


@metric(
    "rms_loc_error",
    "m",
    "RMS distance between the position the controllers saw and "
    "the true one (0 with estimator truth; NaN when not recorded)",
    group="localisation",
)
def _rms_loc_error(tr: Trace, ctx: MetricContext) -> float:
    return _rms(tr["loc_err"]) if "loc_err" in tr else math.nan


@metric(
    "final_loc_error",
    "m",
    "localisation error at the end of the run (dead-reckoning drift on a closed loop)",
    group="localisation",
)
def _final_loc_error(tr: Trace, ctx: MetricContext) -> float:
    return float(tr["loc_err"][-1]) if "loc_err" in tr and len(tr) else math.nan
