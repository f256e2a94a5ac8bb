"""The runs that did not finish, with the gains each used, and the jobs not run yet."""

from __future__ import annotations

import pandas as pd

from pathbench.plots import runs as plots
from pathbench.report import robustness as rb
from pathbench.report.context import swept_gains
from pathbench.report.section import section


@section("failures", order=95)
def failures(ctx, doc) -> None:
    """Diverged, timed-out and failed runs (with gains and perturbations); missing jobs."""
    df = ctx.df
    bad = df[df["status"].isin(["failed", "timeout", "diverged"])]
    if len(bad):
        tuned = {t: list(v["gains"]) for t, v in (ctx.study or {}).get("tuned", {}).items()}
        doc.table(
            f"Runs that did not finish ({len(bad)})",
            failure_table(df, bad, tuned, ctx.perturbed if ctx.study else None),
        )
    if ctx.missing > 0:
        doc.text(
            f"*{ctx.missing} of {ctx.manifest.get('jobs')} jobs have no results yet: rerun "
            f"`pathbench run` to complete the folder.*\n"
        )


def run_gains(row: pd.Series, swept: list[str]) -> str:
    """The gains a run used: ``swept``, those its tracker was swept over or tuned (the
    others are the same in every run of it), or, without any, every gain the run has;
    ``default`` if it has none."""
    if not swept:
        swept = [
            c.removeprefix("tracker.")
            for c, v in row.items()
            if str(c).startswith("tracker.") and pd.notna(v)
        ]
    return plots.gain_label(row, swept)


def failure_table(
    df: pd.DataFrame,
    bad: pd.DataFrame,
    tuned: dict[str, list[str]] | None = None,
    axes: list[str] | None = None,
) -> pd.DataFrame:
    """The runs that did not finish, with the gains each used (:func:`run_gains`: a
    study's ``tuned`` gains per tracker, else those swept), the scenario where the folder
    has several, and the perturbation ``axes`` (default: those of the metrics table)."""
    cols = [c for c in ("course", "speed_kmh", "tracker") if c in bad]
    tbl = bad.set_index("id")[cols].copy()
    if "speed_kmh" in tbl:
        tbl["speed_kmh"] = [f"{v:g}" for v in tbl["speed_kmh"]]
    if "tracker" in df:
        trk = bad["tracker"].dropna().unique()
        gains = {t: (tuned or {}).get(t) or swept_gains(df[df["tracker"] == t]) for t in trk}
        tbl["gains"] = [
            run_gains(row, gains[row["tracker"]]) if row["tracker"] in gains else ""
            for _, row in bad.iterrows()
        ]
    if "scenario" in df and df["scenario"].nunique() > 1:
        tbl["scenario"] = bad["scenario"].to_numpy()
    for c in [c for c in (rb.perturbation_axes(df) if axes is None else axes) if c in bad]:
        tbl[c] = [("–" if v != v else f"{v:g}") if isinstance(v, float) else v for v in bad[c]]
    tbl["status"] = bad["status"].to_numpy()
    tbl["reason"] = bad["reason"].to_numpy()
    return tbl
