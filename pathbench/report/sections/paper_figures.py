"""The paper's figure for every tracker: cte against distance, courses × speeds."""

from __future__ import annotations

import numpy as np
import pandas as pd

from pathbench.plots import runs as plots
from pathbench.report.context import swept_gains
from pathbench.report.section import section

#: at most this many gain settings are drawn per figure (a legend of more is unreadable, and
#: their traces would all be loaded): evenly spread over the sweep, the ends included
MAX_GAINS = 10


def few_gains(rows: pd.DataFrame, gains: list[str]) -> tuple[pd.DataFrame, int, int]:
    """``rows`` restricted to at most :data:`MAX_GAINS` gain settings; how many are shown
    and how many there are."""
    cols = [f"tracker.{g}" for g in gains]
    if not cols:
        return rows, 1, 1
    combos = rows[cols].drop_duplicates().sort_values(cols)
    total = len(combos)
    if total <= MAX_GAINS:
        return rows, total, total
    pick = combos.iloc[np.linspace(0, total - 1, MAX_GAINS).round().astype(int)]
    keep = rows.merge(pick, on=cols, how="inner")["id"]
    return rows[rows["id"].isin(keep)], MAX_GAINS, total


@section("paper_figures", order=50)
def paper_figures(ctx, doc) -> None:
    """Cross-track error against distance, one line per gain, per tracker (not for a study:
    its trackers have one gain each; its driven paths and rankings show them)."""
    if ctx.study:
        return
    head = False
    for trk in ctx.trackers:
        sub = ctx.lateral[ctx.lateral["tracker"] == trk]
        gains = swept_gains(sub)
        sub, shown, total = few_gains(sub, gains)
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
            if shown < total:
                title += f"\n{shown} of {total} gain settings, evenly spread over the sweep"
            if not head:
                doc.text(
                    "## Cross-track error against distance, per tracker\n\nThe paper's "
                    "figures: one grid per tracker (courses × speeds), one line per gain "
                    f"setting (at most {MAX_GAINS}), dotted where the run did not "
                    "finish.\n"
                )
                head = True
            doc.figure(
                f"cte_{trk}",
                plots.cte_grid(runs, ctx.courses, ctx.speeds, title=title),
                f"{trk}: cross-track error against distance travelled",
            )
