"""A study's held-out verdicts along every axis it measured — nominal, perturbed cars, the
tuning replicates, each condition (another plant model, an estimator) — and the verdict that
survives them all (:mod:`pathbench.studies.robust`); for a plant-model condition, the
transfer table (the ranking on the plant the trackers were tuned on and on the other one,
Kendall's τ, the same winner or not)."""

from __future__ import annotations

from pathlib import Path as FsPath

import pandas as pd

from pathbench.report.section import section


@section("verdict_robustness", order=32)
def verdict_robustness(ctx, doc) -> None:
    """Each held-out verdict along every axis, the overall verdict, the transfer tables."""
    from pathbench.studies.study_keys import RANK_BY
    from pathbench.studies.verdicts import MARGIN

    st = ctx.study
    if not st or "split" not in ctx.df or "test" not in set(ctx.df["split"]):
        return
    rank_by = {**RANK_BY, **st.get("rank_by", {})}
    margin = float(st.get("margin", MARGIN))
    root = ctx.res.root
    reps = _read(root / "replicates")
    conds = [(c, _read(root / c["folder"])) for c in st.get("conditions", [])]
    for scen in ctx.scenarios:
        _scenario(ctx, doc, scen, rank_by[scen], margin, reps, conds)


def _read(folder: FsPath) -> pd.DataFrame | None:
    from pathbench.report.context import scenario_column

    f = folder / "metrics.parquet"
    if not f.is_file():
        return None
    df = pd.read_parquet(f)
    if "scenario" not in df:
        df["scenario"] = scenario_column(df)
    return df


def _scenario(ctx, doc, scen, metric, margin, reps, conds) -> None:
    from pathbench.sim.metrics import METRICS
    from pathbench.studies.robust import (
        axis_tally,
        held_out_axes,
        held_out_rows,
        lost_runs,
        robustness_table,
        transfer_table,
    )

    main = held_out_rows(ctx.df, scen)
    if main["tracker"].nunique() < 2:
        return
    nominal = main[main["variant"] == "nominal"] if "variant" in main else main
    st = ctx.study
    gains = {t: [r["gains"] for r in v] for t, v in st.get("replicates", {}).items()}
    axes, cells = held_out_axes(
        ctx.df, reps, [(c["name"], c["kind"], df) for c, df in conds], gains, scen
    )
    tbl, verdicts = robustness_table(axes, cells, metric, margin)
    unit = METRICS.get(metric).unit
    missing = [c["name"] for c, df in conds if df is None]
    doc.text(
        f"## The robustness of each verdict, {scen}, test set\n\n"
        f"Each held-out cell judged by {metric} [{unit}] with the same tie rule along every "
        "axis this study measured: the tuned gains on the nominal car with the true state; "
        "on every perturbed car (the order must hold on each); with each tuning replicate's "
        "gains apart (a winner must win with every replicate's); under each condition (over "
        "its seeds' bootstrap intervals where it has several; a lost seed stays in them). "
        "**true state: all axes** names a winner only when every axis with the true state "
        "names the same one, **overall** when every axis does; a tie when the trackers best "
        "along each axis share one; otherwise the cell depends on the axis (plant-, "
        "localisation- or optimiser-dependent). An axis where no tracker finished ranks "
        "nobody (the cell says so). The table below it counts the runs each tracker lost "
        "along each axis: what a tie may hide."
        + (f" Not run yet: {', '.join(missing)}." if missing else "")
        + "\n"
    )
    doc.table(f"### verdict per axis ({scen}, test set)", tbl)
    tally = axis_tally(verdicts, list(dict.fromkeys(nominal["tracker"])))
    if len(tally):
        tally["cells"] = len(cells)
    doc.table(f"### wins and ties per axis ({scen}, test set)", tally)
    doc.table(
        f"### runs lost per axis ({scen}, test set)",
        lost_runs(axes, cells, metric),
        f"Runs of the held-out cells that did not finish, or never reached what {metric} "
        "measures"
        + (" (a recovery that never stays 2 s in the 0.1 m band)." if scen == "recovery" else "."),
    )
    for per_cell in verdicts.items():
        label, per = per_cell
        ctx.findings.append(f"- {label} ({scen}, test set), every axis: {per['overall'].label}")
    for c, df in conds:
        if df is None or c["kind"] != "plant model":
            continue
        doc.table(
            f"### transfer to {c['name']} ({scen}, test set)",
            transfer_table(
                nominal, held_out_rows(df, scen), cells, metric, margin, ("bicycle", c["name"])
            ),
            f"The trackers were tuned on pathbench's bicycle model of this car and run here "
            f"on {c['name']} with the same gains. A winner that changes with the plant is "
            "plant-dependent, not a winner.",
        )
