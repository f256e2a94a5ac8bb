"""Robustness: each perturbed run against its nominal twin (see :mod:`..robustness`)."""

from __future__ import annotations

import numpy as np
import pandas as pd

from pathbench.plots import runs as plots
from pathbench.report import robustness as rb
from pathbench.report.section import section
from pathbench.sim.metrics import METRICS, names_in


@section("robustness", order=70)
def robustness(ctx, doc) -> None:
    """Degradation figure and tables, comfort and localisation under perturbations, and
    which tracker degrades least (a study's plant variants decide its ties instead: see the
    ranking)."""
    if (
        ctx.study
        or not ctx.perturbed
        or "course" not in ctx.df
        or not ctx.df["course"].notna().any()
    ):
        return
    df = ctx.df[ctx.df["course"].notna()]
    from pathbench.results.files import field_units

    deg = rb.degradation(df)
    summ = rb.summary(df, deg=deg)
    if not len(summ) or not summ["perturbed runs"].any():
        return  # no perturbed run has a nominal twin with an error to compare with
    curves = {a: rb.one_axis_curves(df, a, deg=deg) for a in rb.perturbation_axes(df)}
    curves = {a: t for a, t in curves.items() if len(t)}
    doc.table(
        "Robustness",
        summ,
        "Each perturbed run against its nominal twin (same tracker, gains, course, speed and "
        "seed; every perturbation at nominal). *lost*: the run did not finish although its "
        "twin did; *median ×*: median of RMS cte / twin's RMS cte (lost runs count as "
        "infinitely degraded); medians of RMS cte [m] at nominal and over the finished "
        "perturbed runs.",
    )
    if curves:
        doc.figure(
            "robustness",
            plots.degradation(curves, units=field_units(ctx.res.metrics_path)),
            "RMS cte relative to the nominal twin run against each perturbation (the other "
            "perturbations at nominal; median over courses and speeds; × = median run lost)",
        )
    for a, t in curves.items():
        doc.table(f"### Median RMS cte / nominal against `{a}`", t)
    comfort = _comfort(df, summ.index)
    if comfort is not None:
        doc.table(
            "### Comfort and effort under the perturbations (medians over finished runs)", comfort
        )
    if "estimator" in df and (df["estimator"] == "ekf").any():
        cols = [n for n in names_in("localisation") if n in df]
        ekf = df[(df["estimator"] == "ekf") & (df["status"] == "ok")]
        if cols and len(ekf):
            loc = ekf.groupby("tracker")[cols].median()
            loc.columns = [f"{n} [{METRICS.get(n).unit}]" for n in cols]
            loc.index.name = "tracker"
            doc.table("### Localisation error of the EKF runs (medians over finished runs)", loc)
    ctx.findings.extend(_notes(summ, curves))


def _comfort(df: pd.DataFrame, trackers: pd.Index) -> pd.DataFrame | None:
    """Per tracker and comfort/effort metric: median nominal, perturbed, and their ratio."""
    cols = [n for g in ("comfort", "effort") for n in names_in(g) if n in df]
    nom = df[rb.nominal_mask(df) & (df["status"] == "ok")]
    pert = df[~rb.nominal_mask(df) & (df["status"] == "ok")]
    if not cols or not len(pert):
        return None
    rows = []
    for trk in trackers:
        a = nom[nom["tracker"] == trk][cols].median()
        b = pert[pert["tracker"] == trk][cols].median()
        for c in cols:
            rows.append(
                {
                    "tracker / metric": f"{trk}: {c} [{METRICS.get(c).unit}]",
                    "nominal": a[c],
                    "perturbed": b[c],
                    "×": b[c] / a[c] if a[c] else np.nan,
                }
            )
    return pd.DataFrame(rows).set_index("tracker / metric")


def _notes(summ: pd.DataFrame, curves: dict) -> list[str]:
    best = summ.index[0]
    row = summ.iloc[0]
    notes = []
    if len(summ) > 1:
        notes.append(
            f"- degrades least under the perturbations: **{best}** (lost {int(row['lost'])} of "
            f"{int(row['perturbed runs'])} perturbed runs, median ×{row['median ×']:.2f}); then "
            + ", ".join(
                f"{t} (lost {int(r['lost'])}, ×{r['median ×']:.2f})"
                for t, r in summ.iloc[1:].iterrows()
            )
        )
        acc = summ["perturbed rms_cte"].idxmin()
        if acc != best:
            notes.append(
                f"- but the smallest median RMS cte over the perturbed runs that finished is "
                f"**{acc}**'s ({summ.loc[acc, 'perturbed rms_cte'] * 100:.1f} cm, "
                f"{int(summ.loc[acc, 'lost'])} lost, against "
                f"{row['perturbed rms_cte'] * 100:.1f} cm for {best}): relative robustness "
                f"and absolute accuracy rank differently"
            )
    for a, t in curves.items():
        worst_val = t.index[-1]
        lost = [c for c in t.columns if np.isinf(t.loc[worst_val, c])]
        if lost:
            notes.append(f"- at `{a}` = {worst_val}: the median run is lost for {', '.join(lost)}")
    return notes
