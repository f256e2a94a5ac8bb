"""The paper's figure for every tracker: cte against distance, courses × speeds."""

from __future__ import annotations

from pathbench.report import plots
from pathbench.report.context import swept_gains
from pathbench.report.section import section


@section("paper_figures", order=20)
def paper_figures(ctx, doc) -> None:
    """Cross-track error against distance, one line per gain, per tracker."""
    for trk in ctx.trackers:
        sub = ctx.lateral[ctx.lateral["tracker"] == trk]
        gains = swept_gains(sub)
        runs: dict = {}
        for _, row in sub.iterrows():
            tr = ctx.trace(row["id"])
            if tr is not None:
                tr.meta["status"] = row["status"]
                runs.setdefault((row["course"], row["speed_kmh"]), {})[
                    plots.gain_label(row, gains)
                ] = tr
        if runs:
            title = (
                f"{trk}: cross-track error vs distance, one line per gain (dotted: did not finish)"
            )
            doc.figure(
                f"cte_{trk}",
                plots.cte_grid(runs, ctx.courses, ctx.speeds, title=title),
                f"{trk}: cross-track error against distance travelled",
            )
