"""The score card as files: ``scorecard.md`` (its figure beside it), a self-contained
``scorecard.html`` and ``scorecard.json`` (:meth:`ScoreCard.to_json`), from a
:class:`~pathbench.studies.scorecard.ScoreCard`."""

from __future__ import annotations

import math
from pathlib import Path as FsPath
from typing import Any

import pandas as pd

from pathbench.plots import scorecard as plots_card
from pathbench.report.document import Document
from pathbench.results.files import write_json
from pathbench.studies.scorecard import ScoreCard, counts_text


def _v(x: Any) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "∞ (lost)"
    return f"{x:.4g}"


def write_card(card: ScoreCard, dest: FsPath) -> list[FsPath]:
    """Write the card's three files (and its figure) into ``dest``; returns them."""
    from pathbench.sim.metrics import METRICS

    dest.mkdir(parents=True, exist_ok=True)
    doc = Document(dest)
    ident, suite = card.identity, card.suite
    doc.text(
        f"# Score card: {card.tracker} on {ident['suite']}\n\n**{card.summary()}**\n\n"
        "Two cards are comparable exactly when they name the same suite version, digest and "
        "jobs digest, pathbench version and code digest; the plugin digest says which "
        "version of the tracker this card is of.\n"
    )
    doc.position = 1.0  # the contents after the head
    doc.table("Identity", pd.DataFrame({"value": {k: str(v) for k, v in ident.items()}}))
    _protocol(doc, suite)
    _tuning(doc, card)
    _objective(doc, card)
    _every_tuning(doc, card)
    for scen in card.tally:
        _cells(doc, card, scen)
        lost = pd.DataFrame.from_dict(card.lost.get(scen, {}), orient="index")
        if len(lost):
            lost.index.name = "tracker (lost / runs)"
            doc.table(
                f"Runs lost per axis, {scen}",
                lost,
                "The held-out runs of these cells that did not finish (diverged, timed out at "
                "the suite's limit, failed) or never reached what the metric measures: what a "
                "tie or a loss may hide.",
            )
    units = {m: METRICS.get(m).unit for m in {c.metric for c in card.cells} if m in METRICS}
    panels = {s: [vars(c) for c in card.cells if c.scenario == s] for s in card.tally}
    if card.cells:
        doc.figure(
            "scorecard",
            plots_card.against_best(panels, card.tracker, units),
            f"{card.tracker}'s nominal value in each held-out cell (coloured by its outcome "
            "with the true state: green win, blue tie, red loss, yellow depends on the axis; "
            "each label gives it and the outcome under every condition) against the best "
            "built-in's (grey)",
        )
    comp = pd.DataFrame(card.compute)
    if len(comp):
        doc.table(
            "Compute cost per control step",
            comp.set_index("tracker"),
            "Median over the nominal held-out runs of each run's mean and 99th-percentile "
            "time of one control step [µs] on this machine (the tracker's call alone). A "
            "law tracker (a LawTracker, built in or a plugin's) runs these runs in the "
            "compiled loop, any other (MPC, a steer() in Python) in the Python loop: a Python "
            "call's own overhead is in its times. A mean far above the p99 is a few costly "
            "steps (LQR designs its gain anew for each speed band it enters).",
        )
    files = doc.write("both", f"score card of {card.tracker}", stem="scorecard")
    write_json(dest / "scorecard.json", card.to_json())
    return [*files, dest / "scorecard.json", *doc.figures]


def _protocol(doc: Document, suite: dict[str, Any]) -> None:
    obj = suite["objective"]
    conds = ", ".join(f"{c['name']} ({c['kind']})" for c in suite["conditions"]) or "none"
    doc.text(
        "## Protocol\n\n"
        f"Suite **{suite['version']}** (digest {suite['digest']}"
        + (", shipped with pathbench" if suite["shipped"] else ", a file of its own")
        + f"): every tracker tuned {suite['replicates']} times (optimiser seeds apart) with "
        f"a budget of {suite['budget']} evaluations of the training runs, on J = mean over "
        f"scenarios of the mean over runs of ln {obj['accuracy']} + "
        f"{obj['comfort_weight']:g} · ln {obj['comfort']}; the tuned gains (the replicate "
        "of lowest J) then run on the held-out cells on the nominal car and on "
        f"{', '.join(suite['variants'][1:]) or 'no perturbed car'}, with every replicate's "
        f"gains, and under: {conds}. A cell is judged by {suite['rank_by']['tracking']} "
        f"(tracking) or {suite['rank_by']['recovery']} (recovery) with the one tie rule: "
        f"two values differ only by more than {suite['margin']:.0%} of the better one and "
        "the metric's resolution (on every perturbed car alike); along an axis of several "
        "seeds (the EKF's) only when the bootstrap 95 % intervals of the medians do not "
        "overlap; a winner must win along every axis. Built-ins: "
        f"{', '.join(suite['trackers'])}.\n"
    )


def _tuning(doc: Document, card: ScoreCard) -> None:
    t = card.tuning
    rows = []
    for r in t["replicates"]:
        rows.append(
            {
                "seed": f"{r['seed']}" + (" (tuned gains)" if r["seed"] == t["seed"] else ""),
                "gains": ", ".join(f"{k} = {v:.4g}" for k, v in r["gains"].items()),
                "J": _v(r["objective"]),
                "evaluations": r["evaluations"],
                "at a bound": ", ".join(f"{k} ({v})" for k, v in r["at_bound"].items()) or "-",
                "evidence": "; ".join(r["evidence"]) or "-",
            }
        )
    spread = t["objective_spread"]
    ranges = "; ".join(
        f"{k} {lo:g}–{hi:g}{' log' if sc == 'log' else ''}"
        for k, (lo, hi, sc) in t["bounds"].items()
    )
    doc.table(
        "Tuned gains and convergence",
        pd.DataFrame(rows).set_index("seed") if rows else pd.DataFrame(),
        f"Search ranges (the plugin's Params): {ranges}. J's spread over the replicates "
        f"(max − min): {_v(spread) if spread is not None else '-'}; a small spread with far "
        "apart gains is a flat objective, a large one a tuning that has not converged "
        "within the budget (the held-out replicates axis then says whether it matters).",
    )


def _cells(doc: Document, card: ScoreCard, scen: str) -> None:
    rows = []
    for c in card.cells:
        if c.scenario != scen:
            continue
        rows.append(
            {
                "cell": c.cell,
                card.tracker: _v(c.value),
                "place (nominal)": f"{c.place} of {c.of}" if c.place else "-",
                "best built-in": f"{c.best_builtin} {_v(c.best_value)}"
                if c.best_builtin != "-"
                else "- (none ranked)",
                **c.verdicts,
                "outcome, true state": c.true_state,
                "outcome": c.outcome,
            }
        )
    t, ts = card.tally[scen], card.tally_true_state.get(scen, card.tally[scen])
    metric = next(c.metric for c in card.cells if c.scenario == scen)
    doc.table(
        f"Held-out cells, {scen} (by {metric})",
        pd.DataFrame(rows).set_index("cell"),
        f"Of {sum(t.values())} cells: {counts_text(t)} under every condition; "
        f"{counts_text(ts)} with the true state. Each axis's verdict is the one tie rule "
        f"over every tracker's rows along it; an outcome is a verdict seen from "
        f"{card.tracker} (**outcome**: the overall verdict, every axis; **outcome, true "
        "state**: every axis but the estimators'): win, tie (it shares the best place), "
        "depends (best along some axes only), incomplete (an axis lacks rows), none "
        "finished, or loss. ∞ (lost): the run did not finish, or never reached what the "
        "metric measures.",
    )


def _objective(doc: Document, card: ScoreCard) -> None:
    rank = pd.DataFrame(card.objective_ranking)
    js = [math.inf if x is None else float(x) for x in rank["objective"]]
    rank.insert(0, "place", card.objective_places)
    rank["objective"] = [_v(x) for x in js]
    rank["× the best (e^ΔJ)"] = [
        f"{math.exp(j - js[0]):.3f}" if math.isfinite(j) and math.isfinite(js[0]) else "-"
        for j in js
    ]
    doc.table(
        "Place by the tuning objective",
        rank.set_index("place"),
        "Each tracker's J at its tuned gains on the training runs (the same runs and "
        "objective for all; lower is better). J is a mean of logarithms, so a difference ΔJ "
        "is a factor e^ΔJ on the geometric mean of the objective's product; a place counts "
        f"the trackers better by more than the margin ({card.margin:.0%} on that product: "
        "trackers within it share a place). It is the order on the training runs, not a "
        "held-out verdict (the cells below are).",
    )


def _every_tuning(doc: Document, card: ScoreCard) -> None:
    rows = [
        {
            "tracker": r["tracker"],
            "J": _v(r["objective"]),
            "tuned gains": ", ".join(f"{k} = {v:.4g}" for k, v in r["gains"].items()),
            "at a bound": ", ".join(f"{k} ({v})" for k, v in r["at_bound"].items()) or "-",
            "J spread": _v(r["objective_spread"]) if r["objective_spread"] is not None else "-",
            "evidence (replicates)": "; ".join(r["evidence"]) or "-",
        }
        for r in card.tuning_all
    ]
    doc.table(
        "Tuning of every tracker",
        pd.DataFrame(rows).set_index("tracker"),
        "What each tracker's tuning found and what its evaluations say against it, the "
        "plugin's and the built-ins' alike: the best point of a replicate is its start (the "
        "tracker's defaults), most of its runs did not finish, or it still improved in the "
        "last fifth of the budget. A tracker whose defaults were already good starts nearer "
        "its best: at a small budget, read these flags with its place.",
    )
