"""Accuracy, comfort and effort: every metric of those groups, means at the best gains."""

from __future__ import annotations

from pathbench.metrics import METRICS, names_in
from pathbench.report.section import section

#: (metric group, heading); the columns are the group's metrics, found by group
TABLES = (
    ("accuracy", "Accuracy"),
    ("comfort", "Comfort"),
    ("effort", "Control effort"),
)


@section("metric_tables", order=40)
def metric_tables(ctx, doc) -> None:
    """One table per metric group: each tracker's mean over courses and speeds, best gains."""
    best = ctx.best
    if not len(best):
        return
    for group, heading in TABLES:
        cols = [n for n in names_in(group) if n in best and best[n].notna().any()]
        if not cols:
            continue
        tbl = best.groupby("tracker")[cols].mean()
        tbl.columns = [f"{n} [{METRICS.get(n).unit}]" for n in cols]
        tbl.index.name = "tracker"
        doc.table(f"{heading} (means over courses and speeds, best gains)", tbl)
