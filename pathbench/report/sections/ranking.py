"""Per scenario (tracking, recovery) and split (train, test): the heatmap and the ranking
of the trackers, each at its best gain per cell, with ties called by
:mod:`pathbench.studies.verdicts`."""

from __future__ import annotations

import pandas as pd

from pathbench.plots import runs as plots
from pathbench.report.section import section


@section("ranking", order=30)
def ranking(ctx, doc) -> None:
    """Per scenario (and split): heatmap and ranking, ties called by one rule."""
    from pathbench.studies.study import RANK_BY
    from pathbench.studies.verdicts import MARGIN

    study = ctx.study or {}
    rank_by = {**RANK_BY, **study.get("rank_by", {})}
    margin = float(study.get("margin", MARGIN))
    splits = [s for s in ("train", "test") if "split" in ctx.df and s in set(ctx.df["split"])]
    for scen in ctx.scenarios:
        for split in splits or [None]:
            _scenario_ranking(ctx, doc, scen, split, rank_by[scen], margin)
    if study.get("objective") and "test" in splits:
        for scen in ctx.scenarios:
            _objective_ranking(ctx, doc, scen, "test", margin, study["objective"])


def _objective_ranking(
    ctx, doc, scen: str, split: str, margin: float, objective: dict[str, float]
) -> None:
    """The held-out cells ranked by what the tuning minimised: each run's term of J,
    ``max(accuracy, floor) · max(comfort, floor)^w`` (exp of the log form; the floors make
    any resolution beyond them moot), so a reader sees whether the per-metric ranking and
    the objective agree."""
    import numpy as np

    from pathbench.studies.verdicts import best_gain, judge_cells, tally

    runs = ctx.df[
        (ctx.df["scenario"] == scen) & (ctx.df["split"] == split) & ctx.df["course"].notna()
    ]
    acc, com = objective.get("accuracy", "rms_cte"), objective.get("comfort", "rms_steer_rate")
    if len(set(runs["tracker"])) < 2 or acc not in runs or com not in runs:
        return
    j = np.maximum(runs[acc].to_numpy(float), objective.get("accuracy_floor", 1e-3)) * (
        np.maximum(runs[com].to_numpy(float), objective.get("comfort_floor", 1e-3))
        ** objective.get("comfort_weight", 0.5)
    )
    runs = runs.assign(objective=j)
    cells = ["course", "speed_kmh"]
    rows = best_gain(runs, "objective", cells)
    verdicts = judge_cells(rows, "objective", cells, margin=margin)
    tl = tally(verdicts)
    if not len(tl):
        return
    w = objective.get("comfort_weight", 0.5)
    doc.text(
        f"## Ranking by the tuning objective, {scen}, {split} set\n\n"
        f"The same cells ranked by what the tuning minimised, each run's "
        f"max({acc}, floor) · max({com}, floor)^{w:g} (J is the mean of its logarithm), by "
        f"the same tie rule: where this table and the {scen} ranking by one metric disagree, "
        "a tracker bought accuracy with steering effort or the reverse.\n"
    )
    doc.table(f"### wins and ties by the tuning objective ({scen}, {split} set)", tl)


def _scenario_ranking(ctx, doc, scen: str, split: str | None, metric: str, margin: float) -> None:
    from pathbench.sim.metrics import METRICS
    from pathbench.studies.verdicts import best_gain, judge_cells, resolution_of, tally

    runs = ctx.df[(ctx.df["scenario"] == scen) & ctx.df["course"].notna()]
    if split is not None:
        runs = runs[runs["split"] == split]
    if len(set(runs["tracker"])) < 2:  # nothing to rank
        return
    cells = ["course", "speed_kmh"]
    rows = best_gain(runs, metric, cells)
    verdicts = judge_cells(rows, metric, cells, margin=margin)
    where = f"{scen}" + (f", {split} set" if split else "")
    unit = METRICS.get(metric).unit
    nominal = rows[rows["variant"] == "nominal"] if "variant" in rows else rows
    trackers = list(dict.fromkeys(rows["tracker"]))
    shown = {
        (r["course"], r["speed_kmh"], r["tracker"]): _num(r["status"], r[metric])
        for _, r in nominal.iterrows()
    }
    lines = []
    for key, v in verdicts.items():
        vals = {t: shown.get((key[0], key[1], t), "-") for t in trackers}
        lines.append(
            {
                "course": key[0],
                "speed [km/h]": f"{key[1]:g}",
                **vals,
                "verdict": v.label,
                "margin": _pct(v.margin),
            }
        )
    tbl = pd.DataFrame(lines).set_index("course")
    basis = next((v.basis for v in verdicts.values() if not v.missing), "margin")
    tol = resolution_of(metric)
    res = f" and by more than the metric's resolution, {tol:g} {unit}," if tol else ""
    n_inc = sum(bool(v.missing) for v in verdicts.values())
    inc = (
        f" {n_inc} cell{'s' if n_inc > 1 else ''} lack{'' if n_inc > 1 else 's'} some "
        "tracker's variant or seed rows: incomplete, not judged."
        if n_inc
        else ""
    )
    doc.text(
        f"## Ranking, {where}: {metric} [{unit}]\n\n"
        f"Each tracker at its best gain per cell. A cell names a winner only when it leads the "
        f"runner-up by more than {100 * margin:g} %{res} and the order holds in the same "
        f"sense under the uncertainty measured here ({basis}); otherwise it is a tie. A run "
        f"that did not finish, or never reached what the metric measures, ranks last.{inc}\n"
    )
    _heatmap(ctx, doc, runs, nominal, metric, (scen, split))
    doc.table(f"### {metric} per cell ({where})", tbl)
    tl = tally(verdicts)
    if len(tl):
        doc.table(f"### wins and ties ({where})", tl)
    for key, v in verdicts.items():
        label = f"{key[0]} {key[1]:g} km/h ({where})"
        if v.winner:
            ctx.findings.append(f"- {label}: **{v.winner}** leads by {100 * v.margin:.0f} %")
        elif v.tied:
            ctx.findings.append(
                f"- {label}: {v.label} (within {100 * margin:g} % or {tol:g} {unit}, or "
                "reordered by the uncertainty)"
            )
        elif v.missing:
            ctx.findings.append(f"- {label}: {v.label}")


def _heatmap(
    ctx,
    doc,
    runs: pd.DataFrame,
    nominal: pd.DataFrame,
    metric: str,
    where_key: tuple[str, str | None],
) -> None:
    """The metric per tracker and cell (nominal runs, each tracker at its best gain)."""
    from pathbench.sim.metrics import METRICS

    scen, split = where_key
    where = f"{scen}" + (f", {split} set" if split else "")
    unit = METRICS.get(metric).unit
    cells = ["course", "speed_kmh"]
    ok = nominal[nominal["status"] == "ok"]
    if not len(ok):
        return
    heat = ok.pivot_table(index="tracker", columns=cells, values=metric, aggfunc="median")
    order = [t for t in dict.fromkeys(runs["tracker"]) if t in heat.index]
    cols = [
        c
        for c in dict.fromkeys(zip(runs["course"], runs["speed_kmh"], strict=True))
        if c in heat.columns
    ]
    heat = heat.reindex(index=order, columns=cols)
    style = {} if metric == "rms_cte" else {"label": f"{metric} [{unit}]", "scale": 1.0}
    name = (
        "summary_heatmap"
        if (scen, split) == (ctx.primary, None)
        else (f"heatmap_{scen}" + (f"_{split}" if split else ""))
    )
    what = "RMS cross-track error" if metric == "rms_cte" else metric
    doc.figure(
        name,
        plots.summary_heatmap(
            heat, title=f"{what} ({where}), each tracker at its best gain", **style
        ),
        f"{metric} per tracker, course and speed ({where}; best gain of each; grey: did not "
        "finish, or never reached what the metric measures)",
    )


def _num(status: str, x: float) -> str:
    if status != "ok":
        return status
    if x != x:
        return "not reached"  # finished, but the metric's event never happened
    return f"{x:.4g}"


def _pct(m: float) -> str:
    if m != m:
        return "-"
    return "∞" if m == float("inf") else f"{100 * m:.1f} %"
