"""Accuracy, comfort, effort and progress: every metric of those groups, means at the best
gains."""

from __future__ import annotations

from pathbench.report.section import section
from pathbench.sim.metrics import METRICS, names_in

#: (metric group, heading); the columns are the group's metrics, found by group
TABLES = (
    ("accuracy", "Accuracy"),
    ("comfort", "Comfort"),
    ("effort", "Control effort"),
    ("progress", "Progress (time to the end of the course, mean speed)"),
)


@section("metric_tables", order=40)
def metric_tables(ctx, doc) -> None:
    """One table per metric group: each tracker's mean over courses and speeds, best gains."""
    best = ctx.best
    if not len(best):
        return
    # means over the cells every tracker has (a scored drive of one cell is not averaged
    # against the others' cells)
    cover = {
        t: set(zip(g["course"], g["speed_kmh"], strict=True)) for t, g in best.groupby("tracker")
    }
    shared = set.intersection(*cover.values())
    intro = ""
    if shared and shared != set.union(*cover.values()):
        best = best[[c in shared for c in zip(best["course"], best["speed_kmh"], strict=True)]]
        intro = (
            f"Over the {len(shared)} course/speed cells every tracker has: "
            + ", ".join(f"{c} {v:g} km/h" for c, v in sorted(shared))
            + "."
        )
    where = f", {ctx.primary} runs" if len(ctx.scenarios) > 1 else ""
    for group, heading in TABLES:
        cols = [n for n in names_in(group) if n in best and best[n].notna().any()]
        if not cols:
            continue
        tbl = best.groupby("tracker")[cols].mean()
        tbl.columns = [f"{n} [{METRICS.get(n).unit}]" for n in cols]
        tbl.index.name = "tracker"
        doc.table(f"{heading} (means over courses and speeds, best gains{where})", tbl, intro)
