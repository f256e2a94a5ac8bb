"""The report's head: campaign, job counts, what is missing or failed, perturbation axes."""

from __future__ import annotations

import pandas as pd

from pathbench.report import robustness
from pathbench.report.section import section


@section("overview", order=10)
def overview(ctx, doc) -> None:
    """Title, job counts, missing and failed jobs, perturbation axes."""
    df = ctx.df
    doc.text(f"# pathbench report: {ctx.manifest.get('campaign', ctx.res.root.name)}\n")
    counts = df["status"].value_counts().to_dict()
    doc.text(
        f"{len(df)} jobs with results ({', '.join(f'{v} {k}' for k, v in counts.items())})"
        + (
            f"; **{ctx.missing} jobs missing** (campaign unfinished or interrupted)"
            if ctx.missing > 0
            else ""
        )
        + (f"; **{ctx.failed} failed** (see the table at the end)" if ctx.failed else "")
        + ".\n"
    )
    if ctx.perturbed:
        doc.text(
            "Perturbation axes: "
            + "; ".join(f"`{a}`: {axis_values(df, a)}" for a in ctx.perturbed)
            + ". The tracker and gain sections below compare nominal runs only.\n"
        )


def axis_values(df: pd.DataFrame, axis: str) -> str:
    """The values of a perturbation axis, each once, the nominal one first and marked
    (unless it is the study's variant ``nominal``, which says so itself)."""
    nominal = "nominal" if axis == "variant" else robustness.nominal_value(df, axis)
    vals = sorted(dict.fromkeys(df[axis].dropna()), key=lambda v: v != nominal)
    out = []
    for v in vals:
        text = f"{v:g}" if isinstance(v, float) else str(v)
        out.append(text + (" (nominal)" if v == nominal and text != "nominal" else ""))
    return ", ".join(out)
