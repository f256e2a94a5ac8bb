"""A study's tuning: the same budget for every tracker, the gains found, the evidence
(best objective against evaluations), and train against test side by side."""

from __future__ import annotations

import numpy as np
import pandas as pd

from pathbench.plots import tuning as plots_tuning
from pathbench.report.section import section


@section("study", order=15)
def study(ctx, doc) -> None:
    """Tuned gains, budgets, tuning history; train vs test of the tuned gains."""
    st = ctx.study
    if not st:
        return
    obj = st["objective"]
    doc.text(
        "## Equal-budget tuning\n\n"
        f"Every tracker was tuned by the same optimiser (SciPy differential evolution, seed "
        f"{st['tuning']['seed']}, population {st['tuning']['population']}) with the same "
        f"budget of **{st['budget']} closed-loop evaluations of the training set**, on the "
        f"same objective: J = mean over scenarios of the mean over runs of "
        f"ln {obj['accuracy']} + {obj['comfort_weight']:g} · ln {obj['comfort']} (a run "
        "that does not finish makes J infinite). Gains at an end of their search range are "
        "flagged: there the bound, not the tracker, may set the result. So is a tuning that "
        "says little: its best point is its start (the tracker's defaults, evaluation 0), half "
        "or more of its evaluations did not finish, or its best J still improved in the last "
        "fifth of the budget (not converged).\n"
    )
    rows = []
    for trk, t in st["tuned"].items():
        rows.append(
            {
                "tracker": trk,
                "evaluations": t["evaluations"],
                "tuned gains": ", ".join(f"{k} = {v:g}" for k, v in t["gains"].items()),
                "J": "∞" if t["objective"] is None else f"{t['objective']:.3f}",
                "at a bound": ", ".join(f"{k} ({v})" for k, v in t["at_bound"].items()) or "-",
                "evidence": "; ".join(tuning_flags(t["history"])) or "-",
                "search ranges": "; ".join(
                    f"{k} {lo:g}–{hi:g}{' log' if sc == 'log' else ''}"
                    for k, (lo, hi, sc) in t["bounds"].items()
                ),
            }
        )
    doc.table("Tuned gains", pd.DataFrame(rows).set_index("tracker"))
    hist = {t: [np.inf if x is None else x for x in v["history"]] for t, v in st["tuned"].items()}
    doc.figure(
        "tuning_history",
        plots_tuning.tuning_history(hist),
        "best objective so far against the evaluations spent (equal budgets)",
    )
    _train_vs_test(ctx, doc)


def tuning_flags(history: list[float | None]) -> list[str]:
    """What a tuning's evaluations (J per evaluation, None: a run did not finish) say
    against it: its start was never beaten, most points were infeasible, or it was still
    improving in the last fifth of its budget.

    >>> tuning_flags([-5.1, -5.0, None, None, -4.9])
    ['best is the start (defaults)']
    >>> tuning_flags([-5.0, None, None, -5.2, None, None])
    ['4 of 6 did not finish']
    >>> tuning_flags([-5.0, -5.1, -5.0, -5.1, -5.3])
    ['still improving in the last fifth']
    """
    j = np.array([np.inf if x is None else float(x) for x in history])
    n = len(j)
    if not n:
        return []
    out = []
    if np.isfinite(j[0]) and j[0] <= j.min():
        out.append("best is the start (defaults)")
    bad = int(np.sum(~np.isfinite(j)))
    if 2 * bad >= n:
        out.append(f"{bad} of {n} did not finish")
    head = j[: max(1, int(np.floor(0.8 * n)))]
    if np.isfinite(j.min()) and j.min() < head.min():
        out.append("still improving in the last fifth")
    return out


def _train_vs_test(ctx, doc) -> None:
    """Geometric mean of each scenario's ranking metric, train against test (nominal)."""
    df = ctx.nominal
    if "split" not in df or "scenario" not in df:
        return
    from pathbench.studies.study import RANK_BY

    rank_by = {**RANK_BY, **(ctx.study or {}).get("rank_by", {})}
    out = {}
    for (trk, scen, split), g in df.groupby(["tracker", "scenario", "split"], sort=False):
        metric = rank_by[scen]
        v = np.where(g["status"] == "ok", g[metric].astype(float), np.inf)
        lost = int((~np.isfinite(v) | np.isnan(v)).sum())
        fin = v[np.isfinite(v)]
        gm = float(np.exp(np.mean(np.log(np.maximum(fin, 1e-4))))) if len(fin) else np.nan
        cell = f"{gm:.3g}" + (f" ({lost} of {len(v)} lost)" if lost else "")
        out.setdefault(trk, {})[f"{scen} {metric}, {split}"] = cell
    tbl = pd.DataFrame.from_dict(out, orient="index")
    tbl = tbl[sorted(tbl.columns, key=lambda c: ("recovery" in c, "test" in c))]
    tbl.index.name = "tracker"
    doc.table(
        "Train against test (tuned gains, nominal plant)",
        tbl,
        "Geometric mean over the cells of each split; a tracker that is much worse on the "
        "held-out courses and speeds than on the training ones is over-fitted to them. "
        "A run that did not finish is counted as lost.",
    )
