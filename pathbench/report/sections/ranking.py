"""The summary heatmap and the ranking of trackers, each at its best gain per cell."""

from __future__ import annotations

import pandas as pd

from pathbench.report import plots
from pathbench.report.document import md_table
from pathbench.report.section import section


@section("ranking", order=30)
def ranking(ctx, doc) -> None:
    """Heatmap of RMS cte (tracker × course and speed, best gains) and the ranking."""
    best = ctx.best
    if not len(best):
        return
    heat = best.pivot_table(index="tracker", columns=["course", "speed_kmh"], values="rms_cte")
    heat = heat.reindex(
        index=[t for t in ctx.trackers if t in heat.index],
        columns=[(c, s) for c in ctx.courses for s in ctx.speeds if (c, s) in heat],
    )
    doc.figure(
        "summary_heatmap",
        plots.summary_heatmap(heat, title="RMS cross-track error, each tracker at its best gain"),
        "RMS cross-track error per tracker, course and speed (best gain of each)",
    )
    if len(ctx.trackers) > 1:
        doc.text(ranking_text(best))


def ranking_text(best: pd.DataFrame) -> str:
    """The ranking (mean RMS cte at the best gains, and wins), over the course/speed cells
    the ranked trackers share.

    A tracker (or a scored external drive) that has results on fewer cells than the others
    is not averaged against them over different cells: the full ranking covers the
    trackers that have every cell, and each partial one is ranked with the others on
    the cells it has.
    """
    cover = {
        t: frozenset(zip(g["course"], g["speed_kmh"], strict=True))
        for t, g in best.groupby("tracker")
    }
    full = frozenset().union(*cover.values())
    complete = [t for t, c in cover.items() if c == full]
    partial = [t for t, c in cover.items() if c != full]

    def table(trackers: list[str], cells: frozenset) -> str:
        sub = best[best["tracker"].isin(trackers)]
        sub = sub[[cell in cells for cell in zip(sub["course"], sub["speed_kmh"], strict=True)]]
        rank = sub.groupby("tracker")["rms_cte"].mean().sort_values().to_frame("mean RMS cte [m]")
        rank["wins"] = (
            sub.loc[sub.groupby(["course", "speed_kmh"])["rms_cte"].idxmin(), "tracker"]
            .value_counts()
            .reindex(rank.index)
            .fillna(0)
            .astype(int)
        )
        rank.index.name = "tracker"
        return md_table(rank)

    def cells_text(cells: frozenset) -> str:
        return ", ".join(f"{c} {v:g} km/h" for c, v in sorted(cells))

    out = ["## Ranking (each tracker at its best gain per course and speed)\n"]
    if not partial:
        out.append(table(complete, full))
        return "\n".join(out) + "\n"
    if len(complete) > 1:
        out.append(
            f"Over the {len(full)} course/speed cells that {', '.join(complete)} all "
            f"finished:\n\n{table(complete, full)}"
        )
    for t in partial:
        others = [o for o in cover if o != t and cover[t] <= cover[o]]
        if others:
            out.append(
                f"**{t}** has results on {len(cover[t])} of the {len(full)} cells only "
                f"({cells_text(cover[t])}); it is ranked on those cells alone:\n\n"
                + table([t, *others], cover[t])
            )
        else:
            out.append(
                f"**{t}** has results on {len(cover[t])} cells ({cells_text(cover[t])}) "
                f"that no other tracker covers entirely: not ranked."
            )
    return "\n\n".join(out) + "\n"
