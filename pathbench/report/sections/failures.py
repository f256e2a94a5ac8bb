"""The runs that did not finish, with their gains, and the jobs not run yet."""

from __future__ import annotations

import pandas as pd

from pathbench.report import plots
from pathbench.report import robustness as rb
from pathbench.report.context import swept_gains
from pathbench.report.section import section


@section("failures", order=95)
def failures(ctx, doc) -> None:
    """Diverged, timed-out and failed runs (with gains and perturbations); missing jobs."""
    df = ctx.df
    bad = df[df["status"].isin(["failed", "timeout", "diverged"])]
    if len(bad):
        doc.table(f"Runs that did not finish ({len(bad)})", failure_table(df, bad))
    if ctx.missing > 0:
        doc.text(
            f"*{ctx.missing} of {ctx.manifest.get('jobs')} jobs have no results yet: rerun "
            f"`pathbench run` to complete the folder.*\n"
        )


def failure_table(df: pd.DataFrame, bad: pd.DataFrame) -> pd.DataFrame:
    """The runs that did not finish, with the gains each tracker was swept over."""
    cols = [c for c in ("course", "speed_kmh", "tracker") if c in bad]
    tbl = bad.set_index("id")[cols].copy()
    if "speed_kmh" in tbl:
        tbl["speed_kmh"] = [f"{v:g}" for v in tbl["speed_kmh"]]
    if "tracker" in df:
        swept = {t: swept_gains(df[df["tracker"] == t]) for t in bad["tracker"].dropna().unique()}
        tbl["gains"] = [
            plots.gain_label(row, swept.get(row["tracker"], [])) if row["tracker"] in swept else ""
            for _, row in bad.iterrows()
        ]
    for c in [c for c in rb.perturbation_axes(df) if c in bad]:
        tbl[c] = bad[c].to_numpy()
    tbl["status"] = bad["status"].to_numpy()
    tbl["reason"] = bad["reason"].to_numpy()
    return tbl
