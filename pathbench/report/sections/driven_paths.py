"""The driven paths of each tracker at its best gain, at the highest speed."""

from __future__ import annotations

from pathbench.report import plots
from pathbench.report.section import section


@section("driven_paths", order=55)
def driven_paths(ctx, doc) -> None:
    """Driven paths on every course at the highest speed, best gains, zoomed where worst."""
    best = ctx.best
    if not len(best):
        return
    vmax = max(ctx.speeds)
    head = False
    for course in ctx.courses:
        sel = best[(best["course"] == course) & (best["speed_kmh"] == vmax)]
        traces = ctx.traces(sel, lambda row: row["tracker"])
        if not traces:
            continue
        path = ctx.course_path(sel.iloc[0]["id"])
        if path is not None:
            if not head:
                doc.text(f"## Driven paths at {vmax:g} km/h\n\nEach tracker at its best gain "
                         "on every course, zoomed where it strays furthest.\n")  # fmt: skip
                head = True
            doc.figure(
                f"path_{course}",
                plots.driven_paths(path, traces, title=f"{course} at {vmax:g} km/h, best gains"),
                f"driven path on {course} at {vmax:g} km/h",
            )
