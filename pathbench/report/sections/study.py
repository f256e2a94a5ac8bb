"""A study's tuning: the same budget for every tracker, the gains found, the evidence
(best objective against evaluations), and train against test side by side."""

from __future__ import annotations

import numpy as np
import pandas as pd

from pathbench.plots import tuning as plots_tuning
from pathbench.report.section import section
from pathbench.studies.summary import tuning_flags


@section("study", order=15)
def study(ctx, doc) -> None:
    """Tuned gains, budgets, tuning history; train vs test of the tuned gains."""
    st = ctx.study
    if not st:
        return
    obj = st["objective"]
    doc.text(
        "## Equal-budget tuning\n\n"
        f"Every tracker was tuned by the same optimiser (SciPy differential evolution, "
        f"{_seeds(st['tuning'])}, population {st['tuning']['population']}) with the same "
        f"budget of **{st['budget']} closed-loop evaluations of the training set**"
        f"{_per_replicate(st['tuning'])}, on the "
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
    _replicates(doc, st)
    hist = {t: [np.inf if x is None else x for x in v["history"]] for t, v in st["tuned"].items()}
    doc.figure(
        "tuning_history",
        plots_tuning.tuning_history(hist),
        "best objective so far against the evaluations spent (equal budgets)",
    )
    _train_vs_test(ctx, doc)


def _seeds(tuning: dict) -> str:
    n, s0 = int(tuning.get("replicates", 1)), int(tuning["seed"])
    return f"seed {s0}" if n == 1 else f"seeds {s0}–{s0 + n - 1}"


def _per_replicate(tuning: dict) -> str:
    n = int(tuning.get("replicates", 1))
    return "" if n == 1 else f" in each of {n} replicates (the tuned gains: the lowest J)"


def _replicates(doc, st) -> None:
    """Each tracker's tuning replicates: the gains and J of every seed, their spread, which
    one is the tuned gains, and what each replicate's evaluations say against it."""
    reps = st.get("replicates") or {}
    if max((len(v) for v in reps.values()), default=0) < 2:
        return
    rows = []
    for trk, rs in reps.items():
        js = [np.inf if r["objective"] is None else r["objective"] for r in rs]
        chosen = st["tuned"][trk].get("seed")
        for r, j in zip(rs, js, strict=True):
            rows.append(
                {
                    "tracker": trk,
                    "seed": f"{r['seed']}" + (" (tuned gains)" if r["seed"] == chosen else ""),
                    "gains": ", ".join(f"{k} = {v:.4g}" for k, v in r["gains"].items()),
                    "J": "∞" if not np.isfinite(j) else f"{j:.3f}",
                    "at a bound": ", ".join(f"{k} ({v})" for k, v in r["at_bound"].items()) or "-",
                    "evidence": "; ".join(tuning_flags(r["history"])) or "-",
                }
            )
        fin = [j for j in js if np.isfinite(j)]
        spread = {
            k: (min(r["gains"][k] for r in rs), max(r["gains"][k] for r in rs))
            for k in rs[0]["gains"]
        }
        rows.append(
            {
                "tracker": trk,
                "seed": "spread",
                "gains": ", ".join(f"{k} {lo:.3g}–{hi:.3g}" for k, (lo, hi) in spread.items()),
                "J": f"{max(fin) - min(fin):.3f}" if len(fin) > 1 else "-",
                "at a bound": "-",
                "evidence": "-",
            }
        )
    doc.table(
        "Tuning replicates",
        pd.DataFrame(rows).set_index("tracker"),
        f"Every tracker tuned {max(len(v) for v in reps.values())} times with the same budget, "
        "seeds apart; the replicate with the lowest J gives the tuned gains. The spread row "
        "gives each gain's range over the replicates and J's (max − min): a wide gain range "
        "with a small J range is a flat objective, where the gains found say little.",
    )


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
