"""Scoring recorded drives: the same metrics for a trajectory that was not simulated.

A drive file (CSV with a header row, or Parquet) holds at least ``t`` [s], ``x``,
``y`` [m] and ``yaw`` [rad] of the CG, in the course's frame; it may add any other
trace column (``v``, ``steer``, ``lat_accel``, ``v_ref``, …, see
:data:`pathbench.sim.trace.COLUMNS`). The drive is projected on the course exactly as
the simulator projects the simulated car (same search, same hints), so ``s``,
``cte``, ``heading_err`` and ``kappa`` are recomputed; columns the file lacks are
derived from the positions where that is possible:

* ``dist``: the summed chord lengths between samples;
* ``v`` and the course angle: central differences of ``x, y`` (``np.gradient``);
  ``vx, vy``: ``v`` split along and across the heading;
* ``yaw_rate``: central differences of the unwrapped yaw;
* ``lat_accel``: the acceleration (second differences of ``x, y``) across the heading;

and the rest (``steer``, ``throttle``, ``v_ref`` unless ``speed_kmh`` is given,
``ctrl_ms``, ``loc_err``) are NaN, so the metrics that need them are NaN. A trace
written by ``pathbench simulate --out`` scores to the job's own metrics to
floating-point rounding.
"""

from __future__ import annotations

import hashlib
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from pathbench.core.csvio import read_rows
from pathbench.core.errors import ConfigError
from pathbench.core.registry import suggest
from pathbench.model.courses import Course
from pathbench.model.path import wrap_angle
from pathbench.sim import metrics as _metrics
from pathbench.sim.trace import COLUMNS, END_OF_COURSE, Trace

REQUIRED = ("t", "x", "y", "yaw")
#: recomputed from the course whatever the file says
PROJECTED = ("s", "cte", "heading_err", "kappa")
#: |cte| [m] within which a sample counts as on the course (as the simulator's divergence)
OVERLAP_CTE = 5.0


def read_drive(
    file: str | os.PathLike[str], columns: dict[str, str] | None = None
) -> dict[str, np.ndarray]:
    """The known trace columns of a drive file (CSV or Parquet), checked.

    ``columns`` maps trace column names to the file's own names where they differ,
    e.g. ``{"yaw": "heading", "t": "time"}`` (case-insensitive).

    Raises
    ------
    ConfigError
        Unreadable file, missing required column, non-numeric value, NaN or
        infinity, time not strictly increasing, fewer than 10 rows — naming the
        file, the line (CSV) or row (Parquet) and the column.
    """
    name = str(file)
    rename = {}
    for k, src in (columns or {}).items():
        if k not in COLUMNS:
            raise ConfigError(
                f"unknown trace column '{k}'",
                file=name,
                key="--column",
                hint=suggest(k, list(COLUMNS)),
            )
        rename[str(src).strip().lower()] = k
    if name.endswith(".parquet"):
        cols, where, found = _read_parquet(name, rename)
    else:
        cols, where, found = _read_csv(name, rename)
    for src in rename:
        if src not in found:
            raise ConfigError(
                f"no column '{src}' (columns: {', '.join(found) or 'none'})",
                file=name,
                key="--column",
                hint=suggest(src, found),
            )
    missing = [c for c in REQUIRED if c not in cols]
    if missing:
        raise ConfigError(
            f"missing column{'s' if len(missing) > 1 else ''} {', '.join(missing)} "
            f"(found: {', '.join(found) or 'none'}; need t [s], x [m], y [m], yaw [rad])",
            file=name,
            line=1 if where == "line" else None,
            hint=_rename_hint(missing, [f for f in found if f not in cols]),
        )
    n = len(cols["t"])
    if n < 10:
        raise ConfigError(f"need at least 10 samples, got {n}", file=name)
    offset = 2 if where == "line" else 0
    for k, a in cols.items():
        bad = np.flatnonzero(~np.isfinite(a))
        if len(bad):
            i = int(bad[0])
            raise ConfigError(
                f"{where} {i + offset}: column '{k}' is {a[i]} (NaN or infinite; "
                f"{len(bad)} such value{'s' if len(bad) > 1 else ''})",
                file=name,
                line=i + offset if where == "line" else None,
            )
    dt = np.diff(cols["t"])
    bad = np.flatnonzero(dt <= 0)
    if len(bad):
        i = int(bad[0]) + 1
        t = cols["t"]
        raise ConfigError(
            f"{where} {i + offset}: time does not increase (t = {t[i]:g} s after {t[i - 1]:g} s)",
            file=name,
            line=i + offset if where == "line" else None,
        )
    return cols


def _r(v: float, digits: int) -> float:
    """``v`` rounded for display, without a negative zero."""
    return round(v, digits) + 0.0


#: names other tools give the required columns, for the ``--column`` hint
ALIASES = {
    "t": ("time", "timestamp", "t_s", "time_s", "sec", "seconds"),
    "x": ("x_m", "pos_x", "px", "east", "easting"),
    "y": ("y_m", "pos_y", "py", "north", "northing"),
    "yaw": ("psi", "heading", "theta", "yaw_rad", "yaw_deg", "heading_deg", "psi_deg"),
}


def _rename_hint(missing: list[str], unused: list[str]) -> str | None:
    """``read them with --column yaw=psi`` for missing columns the file has under
    another common (or a close) name."""
    import difflib

    pairs = []
    for m in missing:
        src = next((u for u in unused if u in ALIASES.get(m, ())), None)
        if src is None:
            close = difflib.get_close_matches(m, unused, n=1, cutoff=0.6)
            src = close[0] if close else None
        if src is not None:
            pairs.append(f"--column {m}={src}" + (" --yaw-deg" if "deg" in src else ""))
    if pairs:
        return ("read it with " if len(pairs) == 1 else "read them with ") + " ".join(pairs)
    return "name the file's columns with --column NAME=SOURCE, e.g. --column yaw=psi"


def _read_csv(name: str, rename: dict[str, str]) -> tuple[dict[str, np.ndarray], str, list[str]]:
    found, body = read_rows(name, "the drive")
    header = [rename.get(h, h) for h in found]
    use = [(i, h) for i, h in enumerate(header) if h in COLUMNS]
    rows: list[list[float]] = []
    for line, row in body:
        try:
            rows.append([float(row[i]) if row[i].strip() else math.nan for i, _ in use])
        except (ValueError, IndexError):
            raise ConfigError(
                f"line {line}: expected numbers in {', '.join(h for _, h in use)}, "
                f"got {','.join(row)!r}",
                file=name,
                line=line,
            ) from None
    data = np.array(rows, dtype=float).reshape(-1, len(use))
    return {h: data[:, j] for j, (_, h) in enumerate(use)}, "line", found


def _read_parquet(
    name: str, rename: dict[str, str]
) -> tuple[dict[str, np.ndarray], str, list[str]]:
    import pyarrow.parquet as pq

    try:
        tbl = pq.read_table(name)
    except (OSError, ValueError) as exc:
        raise ConfigError(f"cannot read the drive as Parquet: {exc}", file=name) from None
    out = {}
    found = [k.lower() for k in tbl.column_names]
    for k, low in zip(tbl.column_names, found, strict=True):
        col = rename.get(low, low)
        if col in COLUMNS:
            try:
                out[col] = tbl.column(k).to_numpy(zero_copy_only=False).astype(float)
            except (TypeError, ValueError):
                raise ConfigError(f"column '{k}' is not numeric", file=name) from None
    return out, "row", found


def drive_trace(
    cols: dict[str, np.ndarray],
    course: Course,
    *,
    speed_kmh: float | None = None,
    file: str | None = None,
) -> Trace:
    """A :class:`Trace` of a recorded drive on ``course`` (see the module docstring).

    Raises
    ------
    ConfigError
        The drive does not overlap the course (fewer than half of its samples
        within 5 m of the path, its ends included), e.g. a different coordinate frame.
    """
    path = course.path
    t, x, y, yaw = (np.asarray(cols[k], dtype=float) for k in REQUIRED)
    n = len(t)
    s = np.empty(n)
    cte = np.empty(n)
    he = np.empty(n)
    kap = np.empty(n)
    hint = 0.0
    project = path.project
    for i in range(n):
        ref = project(float(x[i]), float(y[i]), hint)
        hint = ref.s
        s[i], cte[i], kap[i] = ref.s, ref.cte, ref.curvature
        he[i] = wrap_angle(float(yaw[i]) - ref.heading)
    # distance to the path itself (the projection extends the path beyond its ends)
    ends = np.array([path.position(min(max(si, 0.0), path.length)) for si in s])
    gap = np.hypot(x - ends[:, 0], y - ends[:, 1])
    near = gap <= OVERLAP_CTE
    if near.mean() < 0.5:
        x0, y0, h0 = path.start_pose
        raise ConfigError(
            f"the drive does not overlap the course '{course.name}': "
            f"{100 * near.mean():.0f} % of its samples are within {OVERLAP_CTE:g} m of the path "
            f"(median distance {np.median(gap):.1f} m)",
            file=file,
            hint=f"is it in the course's frame? the course starts at ({_r(x0, 3):g}, "
            f"{_r(y0, 3):g}) m heading {_r(math.degrees(h0), 2):g}°",
        )
    out: dict[str, np.ndarray] = {"t": t, "s": s}
    vx_, vy_ = np.gradient(x, t), np.gradient(y, t)
    chords = np.hypot(np.diff(x), np.diff(y))
    out["dist"] = cols.get("dist", np.concatenate([[0.0], np.cumsum(chords)]))
    out["x"], out["y"], out["yaw"] = x, y, yaw
    speed = np.hypot(vx_, vy_)
    out["v"] = cols.get("v", speed)
    slip = np.arctan2(vy_, vx_) - yaw
    out["vx"] = cols.get("vx", out["v"] * np.cos(slip))
    out["vy"] = cols.get("vy", out["v"] * np.sin(slip))
    out["yaw_rate"] = cols.get("yaw_rate", np.gradient(np.unwrap(yaw), t))
    if speed_kmh is not None:
        out["v_ref"] = np.full(n, speed_kmh / 3.6)
    else:
        out["v_ref"] = cols.get("v_ref", np.full(n, math.nan))
    out["cte"], out["heading_err"], out["kappa"] = cte, he, kap
    nan = np.full(n, math.nan)
    out["steer_cmd"] = cols.get("steer_cmd", cols.get("steer", nan))
    out["steer"] = cols.get("steer", nan)
    out["throttle"] = cols.get("throttle", nan)
    if "lat_accel" in cols:
        out["lat_accel"] = cols["lat_accel"]
    else:
        ax, ay = np.gradient(vx_, t), np.gradient(vy_, t)
        out["lat_accel"] = -ax * np.sin(yaw) + ay * np.cos(yaw)
    for k in ("ctrl_ms", "loc_err", "loc_yaw_err"):
        out[k] = cols.get(k, nan)
    ordered = {k: out[k] for k in COLUMNS}
    step = float(np.max(chords)) if n > 1 else 0.0
    end = s[-1] >= path.length - max(1.0, 2.0 * step)
    reason = END_OF_COURSE if end else f"drive ended at s = {s[-1]:.1f} m"
    return Trace(ordered, meta={"status": "ok", "reason": reason, "source": "external"})


@dataclass
class ScoreResult:
    """A scored drive.

    Attributes
    ----------
    trace : Trace
        The drive as a trace on the course.
    metrics : dict
        Every declared metric.
    course : Course
    file : str
        The drive file.
    sha256 : str
        Hash of the file's bytes (its identity in a results folder).
    """

    trace: Trace
    metrics: dict[str, float]
    course: Course
    file: str
    sha256: str

    def to_pandas(self) -> Any:
        """The trace as a DataFrame."""
        return self.trace.to_pandas()

    def plot(self) -> Any:
        """Driven line over the course and cte against distance."""
        from pathbench.plots.runs import job_figure

        return job_figure(self.trace, self.course.path)


def score_drive(
    file: str | os.PathLike[str],
    course: Course,
    *,
    speed_kmh: float | None = None,
    yaw_deg: bool = False,
    columns: dict[str, str] | None = None,
) -> ScoreResult:
    """Read, project and score one drive file.

    Parameters
    ----------
    file
        CSV or Parquet drive (see the module docstring).
    course
        The course it drove, in the same frame.
    speed_kmh
        Reference speed [km/h] (replaces the file's ``v_ref`` column, if any).
    yaw_deg
        The file's yaw column is in degrees.
    columns
        Trace column name → the file's name for it, where they differ.
    """
    cols = read_drive(file, columns)
    if yaw_deg:
        cols["yaw"] = np.radians(cols["yaw"])
    trace = drive_trace(cols, course, speed_kmh=speed_kmh, file=str(file))
    digest = hashlib.sha256(Path(file).read_bytes()).hexdigest()
    return ScoreResult(trace, _metrics.compute(trace, course.path), course, str(file), digest)


def external_job(result: ScoreResult, label: str, speed_kmh: float | None) -> Any:
    """A :class:`~pathbench.campaign.job.Job` standing for a scored drive in a results folder.

    Its id hashes the file's bytes, the course and the label, so scoring the same
    drive again replaces its record instead of adding one.
    """
    import dataclasses

    from pathbench.campaign.job import Job

    c = result.course
    v = speed_kmh
    if v is None:
        vr = result.trace["v_ref"]
        v = float(np.median(vr)) * 3.6 if np.all(np.isfinite(vr)) else None
    if v is None:
        v = round(float(np.median(result.trace["v"])) * 3.6, 1)
    spec = {
        "source": "external",
        "file": os.path.abspath(result.file),
        "sha256": result.sha256,
        "label": label,
        "course": {"name": c.name, "kind": c.kind, "params": dataclasses.asdict(c.params)},
        "speed_kmh": float(v),
    }
    # a drive that starts off the path is a recovery run (it has recovery metrics)
    from pathbench.sim.metrics import MetricContext, recovery_of

    start = "tracking" if recovery_of(result.trace, MetricContext(c.path)) is None else "recovery"
    axes = {
        "course": c.name,
        "speed_kmh": float(v),
        "tracker": label,
        "source": "external",
        "scenario": start,
    }
    return Job(spec=spec, axes=axes)
