"""Long drives: per course of a kilometre or more (or of several laps), every tracker at
every speed cap — accuracy, the margin to the track's edges, the time taken — and which runs
were lost, and where."""

from __future__ import annotations

import re
from typing import Any

import pandas as pd

from pathbench.report.section import section


def course_paths(ctx: Any) -> dict[str, Any]:
    """Course name → its :class:`~pathbench.model.path.Path` (:meth:`ReportContext.course_path`)."""
    lat = ctx.lateral
    paths = {c: ctx.course_path(lat[lat["course"] == c].iloc[0]["id"]) for c in ctx.courses}
    return {c: p for c, p in paths.items() if p is not None}


def _where_lost(reason: Any) -> str:
    m = re.search(r"at s = ([-\d.]+) m", str(reason or ""))
    return f"at s = {float(m.group(1)):.0f} m" if m else str(reason or "")


def _time(t: float) -> str:
    """A course time [s], or – for a run that ended before the course did (a duration)."""
    return "–" if pd.isna(t) else f"{t:.1f}"


def _cell(rows: pd.DataFrame) -> tuple[pd.Series | None, str]:
    """The best finished run of one tracker and speed (lowest RMS cte), or why none."""
    done = rows[rows["status"] == "ok"]
    if len(done):
        return done.loc[done["rms_cte"].idxmin()], ""
    if not len(rows):
        return None, "not run"
    first = rows.iloc[0]
    return None, f"{first['status']} {_where_lost(first.get('reason'))}".strip()


def drive_table(runs: pd.DataFrame, speeds: list[float]) -> tuple[pd.DataFrame, dict]:
    """Rows tracker, columns per speed cap: RMS cte, min margin to edge, course time; and
    the runs lost per speed (``{speed: [(tracker, where)]}``)."""
    table: dict[str, dict[str, Any]] = {}
    lost: dict[float, list[tuple[str, str]]] = {v: [] for v in speeds}
    for trk, g in runs.groupby("tracker", sort=False):
        row: dict[str, Any] = {}
        for v in speeds:
            best, why = _cell(g[g["speed_kmh"] == v])
            head = f"{v:g} km/h"
            if best is None:
                row |= {
                    f"{head}: rms_cte [m]": why,
                    f"{head}: margin [m]": "–",
                    f"{head}: time [s]": "–",
                }
                lost[v].append((str(trk), why))
            else:
                row |= {
                    f"{head}: rms_cte [m]": float(best["rms_cte"]),
                    f"{head}: margin [m]": float(best["min_margin_to_edge"]),
                    f"{head}: time [s]": _time(best["course_time"]),
                }
        table[str(trk)] = row
    df = pd.DataFrame.from_dict(table, orient="index")
    df.index.name = "tracker"
    return df, lost


def _describe(course: str, path: Any) -> str:
    laps = f", {path.laps} laps of {path.lap_length:.0f} m" if path.laps > 1 else ""
    lane = (
        "the lane is the track's own edges"
        if path.has_widths
        else "no track widths: the lane is the 0.5 m band"
    )
    return f"The course {course} is {path.length / 1000:.2f} km long{laps}; {lane}"


@section("long_drives", order=45)
def long_drives(ctx, doc) -> None:
    """One table per long course: each tracker at each speed cap it was run at (best
    gains)."""
    if not len(ctx.lateral):
        return
    from pathbench.plots.track import is_long

    for course, path in course_paths(ctx).items():
        if not is_long(path):
            continue
        runs = ctx.lateral[ctx.lateral["course"] == course]
        speeds = sorted(runs["speed_kmh"].dropna().unique())  # those this course was run at
        tbl, lost = drive_table(runs, speeds)
        intro = (
            f"{_describe(course, path)}. Best finished run of each tracker at each speed "
            "(the cap of a curvature-limited profile, if the campaign has one): RMS cte, "
            "the smallest margin from the CG to the lane edge (negative: beyond it), and "
            "the time to the end of the course."
        )
        doc.table(f"Long drive: {course}", tbl, intro)
        parts = []
        if not any(lost.values()):
            parts.append("every tracker finishes at every speed")
        for v in speeds:
            if lost[v]:
                who = ", ".join(f"{t} ({why})" for t, why in lost[v])
                parts.append(f"at {v:g} km/h lost {who}")
            elif any(lost.values()):
                parts.append(f"every tracker finishes at {v:g} km/h")
        top = runs[(runs["status"] == "ok") & (runs["speed_kmh"] == max(speeds))]
        times = top["course_time"].dropna()
        if len(times) > 1:
            lo, hi = float(times.min()), float(times.max())
            parts.append(
                f"course times at {max(speeds):g} km/h {lo:.1f}–{hi:.1f} s "
                f"({(hi - lo) / lo * 100:.1f} % apart: the speed profile sets the "
                "pace, so the trackers differ in accuracy, not in time)"
                if (hi - lo) / lo < 0.02
                else f"course times at {max(speeds):g} km/h {lo:.1f}–{hi:.1f} s"
            )
        ctx.findings.append(
            f"- long drive {course} ({path.length / 1000:.2f} km): " + "; ".join(parts)
        )
