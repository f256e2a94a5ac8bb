"""The runs that did not finish, with the gains each used, and the jobs not run yet."""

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


def run_gains(row: pd.Series, swept: list[str]) -> str:
    """The gains a run used: those its tracker was swept over (the others are the same in
    every run of it), or, where none was swept (one setting, e.g. a study's tuned gains),
    every gain the run has; ``default`` if it has none."""
    if not swept:
        swept = [c.removeprefix("tracker.") for c, v in row.items()
                 if str(c).startswith("tracker.") and pd.notna(v)]  # fmt: skip
    return plots.gain_label(row, swept)


def failure_table(df: pd.DataFrame, bad: pd.DataFrame) -> pd.DataFrame:
    """The runs that did not finish, with the gains each used (:func:`run_gains`)."""
    cols = [c for c in ("course", "speed_kmh", "tracker") if c in bad]
    tbl = bad.set_index("id")[cols].copy()
    if "speed_kmh" in tbl:
        tbl["speed_kmh"] = [f"{v:g}" for v in tbl["speed_kmh"]]
    if "tracker" in df:
        swept = {t: swept_gains(df[df["tracker"] == t]) for t in bad["tracker"].dropna().unique()}
        tbl["gains"] = [
            run_gains(row, swept[row["tracker"]]) if row["tracker"] in swept else ""
            for _, row in bad.iterrows()
        ]
    for c in [c for c in rb.perturbation_axes(df) if c in bad]:
        tbl[c] = [("–" if v != v else f"{v:g}") if isinstance(v, float) else v for v in bad[c]]
    tbl["status"] = bad["status"].to_numpy()
    tbl["reason"] = bad["reason"].to_numpy()
    return tbl
