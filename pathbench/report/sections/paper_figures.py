"""The paper's figure for every tracker: cte against distance, courses × speeds."""

from __future__ import annotations

from pathbench.report import plots
from pathbench.report.context import swept_gains
from pathbench.report.section import section


@section("paper_figures", order=20)
def paper_figures(ctx, doc) -> None:
    """Cross-track error against distance, one line per gain, per tracker (not for a study:
    its trackers have one gain each; its driven paths and rankings show them)."""
    if ctx.study:
        return
    for trk in ctx.trackers:
        sub = ctx.lateral[ctx.lateral["tracker"] == trk]
        gains = swept_gains(sub)
        runs: dict = {}

        def key(r, g=gains):
            return r["course"], r["speed_kmh"], plots.gain_label(r, g)

        keyed = ctx.traces(sub, key)
        for (course, kmh, label), tr in keyed.items():
            runs.setdefault((course, kmh), {})[label] = tr
        if runs:
            title = (
                f"{trk}: cross-track error vs distance, one line per gain (dotted: did not finish)"
            )
            doc.figure(
                f"cte_{trk}",
                plots.cte_grid(runs, ctx.courses, ctx.speeds, title=title),
                f"{trk}: cross-track error against distance travelled",
            )
