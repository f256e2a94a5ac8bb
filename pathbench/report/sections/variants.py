"""Variants of one tracker against each other (e.g. MPC on the kinematic and on the dynamic
prediction model): per scenario and split, cell by cell, with ties called by
:mod:`pathbench.studies.verdicts`, and the median ratio of the ranking metric."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from pathbench.report.section import section


@section("variants", order=31)
def variants(ctx, doc) -> None:
    """What a variant of a tracker is worth against the plain one, cell by cell."""
    from pathbench.studies.study import RANK_BY
    from pathbench.studies.verdicts import MARGIN

    if not ctx.variants or "course" not in ctx.df:
        return
    have = set(ctx.df["tracker"].dropna())
    study = ctx.study or {}
    rank_by = {**RANK_BY, **study.get("rank_by", {})}
    margin = float(study.get("margin", MARGIN))
    splits = [s for s in ("train", "test") if "split" in ctx.df and s in set(ctx.df["split"])]
    rows = []
    for label, base in ctx.variants.items():
        if label not in have or base not in have:
            continue
        for scen in ctx.scenarios:
            for split in splits or [None]:
                row = _pair(ctx, base, label, scen, split, rank_by[scen], margin)
                if row:
                    rows.append(row)
    if not rows:
        return
    tbl = pd.DataFrame(rows).set_index("variant")
    doc.text(
        "## Variants of one tracker\n\n"
        "Each named variant against the tracker it varies (the same law; here, e.g., MPC's "
        "prediction model), each at its own best (tuned) gain per cell: cells where the "
        f"variant is better by more than {100 * margin:g} % and stays better on every plant "
        "variant, ties, cells where it is worse; and the median over cells of the ratio "
        "variant / base of the ranking metric (below 1: the variant is better).\n"
    )
    doc.table("### variant against its base", tbl)
    for r in rows:
        ctx.findings.append(
            f"- {r['variant']} against {r['base']} ({r['scenario']}"
            + (f", {r['split']} set" if r["split"] != "-" else "")
            + f"): better in {r['better']} of {r['cells']} cells, tied in {r['tied']}, worse "
            f"in {r['worse']}; median {r['metric']} ratio {r['median ratio']}"
        )


def _pair(
    ctx, base: str, label: str, scen: str, split: str | None, metric: str, margin: float
) -> dict | None:
    from pathbench.studies.verdicts import best_gain, judge_cells

    runs = ctx.df[
        (ctx.df["scenario"] == scen)
        & ctx.df["course"].notna()
        & ctx.df["tracker"].isin([base, label])
    ]
    if split is not None:
        runs = runs[runs["split"] == split]
    if set(runs["tracker"]) != {base, label}:
        return None
    cells = ["course", "speed_kmh"]
    best = best_gain(runs, metric, cells)
    verdicts = judge_cells(best, metric, cells, margin=margin)
    better = sum(1 for v in verdicts.values() if v.winner == label)
    worse = sum(1 for v in verdicts.values() if v.winner == base)
    tied = sum(1 for v in verdicts.values() if v.winner is None and len(v.tied) > 1)
    ratios = []
    for v in verdicts.values():
        a, b = v.values.get(base, math.inf), v.values.get(label, math.inf)
        if math.isfinite(a) and math.isfinite(b) and a > 0:
            ratios.append(b / a)
    med = f"{float(np.median(ratios)):.2f}" if ratios else "-"
    return {
        "variant": label,
        "base": base,
        "scenario": scen,
        "split": split or "-",
        "metric": metric,
        "cells": len(verdicts),
        "better": better,
        "tied": tied,
        "worse": worse,
        "median ratio": med,
    }
