"""Findings on the lateral runs: each tracker's sensitivity to its gains (who is best per
cell is the ranking section's, under the tie rule)."""

from __future__ import annotations

import numpy as np

from pathbench.report.context import swept_gains
from pathbench.report.section import section


@section("gain_findings", order=85)
def gain_findings(ctx, doc) -> None:
    """Gain sensitivity and divergences of each tracker."""
    if not len(ctx.best) or len(ctx.trackers) < 2:
        return
    notes = ctx.findings
    spread = []
    for trk in ctx.trackers:
        sub = ctx.lateral[ctx.lateral["tracker"] == trk]
        if swept_gains(sub):
            g = sub.groupby(["course", "speed_kmh"])
            ratio = (g["rms_cte"].max() / g["rms_cte"].min()).replace([np.inf], np.nan)
            div = int((sub["status"] == "diverged").sum())
            spread.append((trk, float(np.nanmedian(ratio)), div, len(sub)))
    for trk, r, div, n in sorted(spread, key=lambda x: x[1]):
        notes.append(
            f"- gain sensitivity of **{trk}**: worst/best RMS cte over its gain sweep "
            f"is ×{r:.1f} (median over courses and speeds); {div} of {n} runs diverged"
        )
