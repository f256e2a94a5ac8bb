"""The driven paths of each tracker at its best gain, at the highest speed."""

from __future__ import annotations

from typing import Any

import pandas as pd

from pathbench.plots import runs as plots
from pathbench.report.section import section


@section("driven_paths", order=55)
def driven_paths(ctx, doc) -> None:
    """Driven paths on every course at the highest speed, best gains, zoomed where worst;
    a tracker with no finished run there is drawn up to where it was lost, or named."""
    best = ctx.best
    if not len(best):
        return
    vmax = max(ctx.speeds)
    lat = ctx.lateral
    head = False
    for course in ctx.courses:
        sel = best[(best["course"] == course) & (best["speed_kmh"] == vmax)]
        cell = lat[(lat["course"] == course) & (lat["speed_kmh"] == vmax)]
        traces = ctx.traces(sel, lambda row: row["tracker"])
        drawn, named = lost_runs(ctx, cell[~cell["tracker"].isin(set(sel["tracker"]))])
        if not traces and not drawn:
            continue
        traces = dict(sorted({**traces, **drawn}.items()))  # by tracker, as ctx.best
        path = ctx.course_path((sel if len(sel) else cell).iloc[0]["id"])
        if path is not None:
            if not head:
                doc.text(
                    f"## Driven paths at {vmax:g} km/h\n\nEach tracker at its best gain "
                    "on every course, zoomed where it strays furthest.\n"
                )
                head = True
            title = f"{course} at {vmax:g} km/h, best gains"
            fig = plots.driven_paths(path, traces, title=title, lost=named)
            doc.figure(f"path_{course}", fig, f"driven path on {course} at {vmax:g} km/h")


def lost_runs(ctx: Any, runs: pd.DataFrame) -> tuple[dict[str, Any], dict[str, str]]:
    """Of each tracker in ``runs`` (none of which finished): its first run that kept a
    trace (tagged with its status and reason), or, when none did, how and where its first
    run was lost."""
    from pathbench.plots.track import where_lost

    drawn: dict[str, Any] = {}
    named: dict[str, str] = {}
    for trk, g in runs.groupby("tracker", sort=True):
        for _, row in g.iterrows():
            tr = ctx.trace(row["id"])
            if tr is not None:
                tr.meta.update(status=row["status"], reason=row.get("reason", ""))
                drawn[str(trk)] = tr
                break
        else:
            first = g.iloc[0]
            named[str(trk)] = where_lost(first["status"], first.get("reason"))
    return drawn, named
