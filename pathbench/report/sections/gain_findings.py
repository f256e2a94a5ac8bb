"""Findings on the lateral runs: the best tracker per course and speed band, and each
tracker's sensitivity to its gains."""

from __future__ import annotations

import numpy as np

from pathbench.report.context import swept_gains
from pathbench.report.section import section

#: (lower, upper] speed bands [km/h]
BANDS = (
    (0, 15, "low speed (≤ 15 km/h)"),
    (15, 25, "mid speed (15–25 km/h)"),
    (25, 1e9, "high speed (> 25 km/h)"),
)


@section("gain_findings", order=85)
def gain_findings(ctx, doc) -> None:
    """Best tracker per course and speed band; gain sensitivity and divergences."""
    best = ctx.best
    if not len(best) or len(ctx.trackers) < 2:
        return
    notes = ctx.findings
    for course in ctx.courses:
        for lo, hi, band in BANDS:
            sel = best[
                (best["course"] == course) & (best["speed_kmh"] > lo) & (best["speed_kmh"] <= hi)
            ]
            if not len(sel):
                continue
            m = sel.groupby("tracker")["rms_cte"].mean().sort_values()
            kmh = ", ".join(f"{v:g}" for v in sorted(sel["speed_kmh"].unique()))
            notes.append(
                f"- {course}, {band} at {kmh} km/h: best **{m.index[0]}** "
                f"(RMS cte {m.iloc[0] * 100:.1f} cm)"
                + (f", then {m.index[1]} ({m.iloc[1] * 100:.1f} cm)" if len(m) > 1 else "")
            )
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
