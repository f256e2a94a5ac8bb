"""The score card of an evaluation (:mod:`pathbench.studies.evaluate`): where a plugin's
tracker stands against the suite's built-ins, judged by the one tie rule.

Every held-out cell of the suite (course × speed, tracking and recovery apart) is judged
along every axis the suite measures — nominal, the perturbed cars, each tuning
replicate's gains, each condition (CommonRoad's model, the EKF) — over the rows of both
study folders, exactly as a study's own report judges its cells
(:func:`pathbench.studies.robust.robustness_table`). The plugin's **outcome** in a cell is
the overall verdict seen from it (and, apart, the verdict with the true state: every axis
but the estimators', so that a tie the EKF's noise makes is not read as a tie with a
perfect state):

* ``win``: it wins along every axis;
* ``tie``: the overall verdict is a tie it is part of;
* ``depends``: it is best along some axis but not all (the cell is plant-, localisation- or
  optimiser-dependent);
* ``incomplete``: some axis lacks a row (nothing is called);
* ``none ranked``: no tracker finished, or reached what the metric measures (a recovery
  that never settles), along any axis: nobody is ranked;
* ``loss``: otherwise.

Its place by the tuning objective is by its J on the training set (the same objective and
runs for every tracker) among the built-ins' tuned J, trackers within the margin on the
objective's product sharing a place (:attr:`ScoreCard.objective_places`). The compute
cost is the median over the nominal held-out runs of each tracker's mean and
99th-percentile time of one control step (``ctrl_ms_mean``, ``ctrl_ms_p99``); a law
tracker (built in or a plugin's ``LawTracker``) runs those runs in the compiled loop, any
other tracker (MPC, a plugin's ``steer`` in Python) in the Python loop, and the table says
which.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from pathlib import Path as FsPath
from typing import Any

import numpy as np
import pandas as pd

from pathbench.studies.evaluate import Evaluation
from pathbench.studies.robust import TRUE_STATE, Verdict, held_out_axes, robustness_table
from pathbench.studies.summary import read_summary, tuning_flags
from pathbench.studies.verdicts import judge

OUTCOMES = ("win", "tie", "loss", "depends", "incomplete", "none ranked")


@dataclass
class Cell:
    """The plugin in one held-out cell."""

    scenario: str
    cell: str
    metric: str
    #: the plugin's nominal value (∞: did not finish)
    value: float
    #: the best built-in and its nominal value
    best_builtin: str
    best_value: float
    #: the plugin's place by the nominal value (1 + the trackers better by the tie rule;
    #: 0: nobody ranked) of ``of`` trackers
    place: int
    of: int
    #: axis → the verdict along it (``overall`` last)
    verdicts: dict[str, str]
    #: the plugin's outcome under every condition (the ``overall`` verdict)
    outcome: str
    #: its outcome with the true state (every axis but the estimators': the ``true state:
    #: all axes`` verdict; the overall one when the suite has no estimator)
    true_state: str = ""


@dataclass
class ScoreCard:
    """A score card (``to_json()``: what ``scorecard.json`` holds)."""

    tracker: str
    identity: dict[str, Any]
    suite: dict[str, Any]
    tuning: dict[str, Any]
    objective_ranking: list[dict[str, Any]]
    cells: list[Cell]
    compute: list[dict[str, Any]]
    #: scenario → outcome → cells, under every condition
    tally: dict[str, dict[str, int]] = field(default_factory=dict)
    #: the same with the true state (equal to ``tally`` without an estimator axis)
    tally_true_state: dict[str, dict[str, int]] = field(default_factory=dict)
    #: wall times [s]: the built-ins' study when it was computed, this call's look-up (or
    #: computation) of it, and the plugin's tuning and test
    wall: dict[str, float | None] = field(default_factory=dict)
    #: every tracker's tuning: J, gains, gains at a bound, what its evaluations say
    tuning_all: list[dict[str, Any]] = field(default_factory=list)
    #: scenario → tracker → axis → ``lost / runs`` (what a tie may hide)
    lost: dict[str, dict[str, dict[str, str]]] = field(default_factory=dict)

    @property
    def margin(self) -> float:
        return float(self.suite.get("margin", 0.05))

    @property
    def objective_places(self) -> list[int]:
        """Each tracker's place by J (in :attr:`objective_ranking`'s order): 1 + the trackers
        whose J is lower by more than the margin on the objective's product (ln(1 +
        margin) on J), so trackers within it share a place."""
        js, tol = [_j(r) for r in self.objective_ranking], math.log1p(self.margin)
        return [1 + sum(k < j - tol for k in js) for j in js]

    @property
    def objective_place(self) -> int:
        """The plugin's place by J."""
        names = [r["tracker"] for r in self.objective_ranking]
        return self.objective_places[names.index(self.tracker)]

    @property
    def objective_ties(self) -> list[str]:
        """The trackers whose J is within the margin of the plugin's."""
        mine = _j(next(r for r in self.objective_ranking if r["tracker"] == self.tracker))
        tol = math.log1p(self.margin)
        return [
            r["tracker"]
            for r in self.objective_ranking
            if r["tracker"] != self.tracker and abs(_j(r) - mine) <= tol
        ]

    def summary(self) -> str:
        """``mine: 2 wins, 5 ties, 3 losses of 10 held-out tracking cells with the true
        state, 1 win, 7 ties, 2 losses under every condition; …; 3rd of 8 by the tuning
        objective`` (the true state's counts only where they differ)."""
        parts = []
        for scen, t in self.tally.items():
            ts = self.tally_true_state.get(scen, t)
            n = f"of {sum(t.values())} held-out {scen} cells"
            if ts != t:
                parts.append(
                    f"{counts_text(ts)} {n} with the true state, {counts_text(t)} "
                    "under every condition"
                )
            else:
                parts.append(f"{counts_text(t)} {n} under every condition")
        ties = self.objective_ties
        place = ("tied " if ties else "") + (
            f"{_ordinal(self.objective_place)} of {len(self.objective_ranking)}"
        )
        return f"{self.tracker}: " + "; ".join(parts) + f"; {place} by the tuning objective"

    def to_json(self) -> dict[str, Any]:
        out = asdict(self)
        out["summary"] = self.summary()
        out["objective_place"] = self.objective_place
        #: each scenario's axes in the order of the verdicts (JSON's objects are unordered)
        out["axes"] = {
            s: list(next(c.verdicts for c in self.cells if c.scenario == s)) for s in self.tally
        }
        return out


def _j(row: dict[str, Any]) -> float:
    return math.inf if row.get("objective") is None else float(row["objective"])


def counts_text(t: dict[str, int]) -> str:
    """``2 wins, 5 ties, 3 losses`` (and ``, 1 depends``, … where there are such cells)."""
    words = [_count(t["win"], "win"), _count(t["tie"], "tie"), _count(t["loss"], "loss")]
    return ", ".join(words + [f"{t[k]} {k}" for k in OUTCOMES[3:] if t[k]])


def _count(n: int, word: str) -> str:
    plural = {"win": "wins", "tie": "ties", "loss": "losses"}[word]
    return f"{n} {word if n == 1 else plural}"


def _ordinal(n: int) -> str:
    suffix = "th" if 10 <= n % 100 <= 20 else {1: "st", 2: "nd", 3: "rd"}.get(n % 10, "th")
    return f"{n}{suffix}"


def outcome_of(v: Verdict, tracker: str) -> str:
    """The plugin's outcome in a cell from the overall verdict (module docstring)."""
    if not v.complete:
        return "incomplete"
    if not v.best and not v.depends:
        return "none ranked"
    if v.winner == tracker:
        return "win"
    if tracker in v.best:
        return "depends" if v.depends else "tie"
    return "loss"


def _read(folder: FsPath) -> pd.DataFrame | None:
    f = folder / "metrics.parquet"
    return pd.read_parquet(f) if f.is_file() else None


def _both(a: FsPath, b: FsPath, sub: str = "") -> pd.DataFrame | None:
    parts = [df for df in (_read(a / sub), _read(b / sub)) if df is not None]
    return pd.concat(parts, ignore_index=True) if len(parts) == 2 else None


def score_card(ev: Evaluation) -> ScoreCard:
    """The score card of an evaluation, from its two study folders."""
    st = ev.suite.study
    mine, theirs = read_summary(ev.out) or {}, read_summary(ev.builtins) or {}
    main = _both(ev.builtins, ev.out)
    if main is None:
        raise FileNotFoundError(f"no metrics.parquet in {ev.builtins} and {ev.out}")
    reps = _both(ev.builtins, ev.out, "replicates")
    conds = [
        (c.name, c.kind, _both(ev.builtins, ev.out, f"conditions/{c.slug}")) for c in st.conditions
    ]
    gains = {
        t: [r["gains"] for r in v]
        for s in (theirs, mine)
        for t, v in s.get("replicates", {}).items()
    }
    cells: list[Cell] = []
    tally: dict[str, dict[str, int]] = {}
    truth: dict[str, dict[str, int]] = {}
    lost: dict[str, dict[str, dict[str, str]]] = {}
    for scen, metric in st.rank_by.items():
        got, lost_tbl = _cells(ev.plugin.tracker, main, reps, conds, gains, scen, metric, st.margin)
        if got:
            cells += got
            tally[scen] = {k: sum(c.outcome == k for c in got) for k in OUTCOMES}
            truth[scen] = {k: sum(c.true_state == k for c in got) for k in OUTCOMES}
            lost[scen] = {str(t): dict(r) for t, r in lost_tbl.iterrows()}
    tuned = {**theirs.get("tuned", {}), **mine.get("tuned", {})}
    replicates = {**theirs.get("replicates", {}), **mine.get("replicates", {})}
    return ScoreCard(
        ev.plugin.tracker,
        _identity(ev),
        ev.suite.describe(),
        _tuning(replicates.get(ev.plugin.tracker, []), tuned.get(ev.plugin.tracker, {})),
        _objective_ranking(tuned),
        cells,
        _compute(main, ev),
        tally,
        truth,
        {
            "builtins_computed_s": ev.builtins_info.get("wall_s"),
            "builtins_this_call_s": ev.stages.get("built-ins"),
            "plugin_s": ev.stages.get("plugin"),
        },
        [_tuning_row(t, tuned[t], replicates.get(t, [])) for t in tuned],
        lost,
    )


def _spread(reps: list[dict[str, Any]]) -> float | None:
    """J's max − min over the replicates that finished (None: fewer than two)."""
    js = [float(r["objective"]) for r in reps if r["objective"] is not None]
    return (max(js) - min(js)) if len(js) > 1 else None


def _tuning_row(tracker: str, tuned: dict[str, Any], reps: list[dict[str, Any]]) -> dict:
    """One tracker's tuning in a row: what it found and what its evaluations say."""
    flags = sorted({f for r in reps for f in tuning_flags(r["history"])})
    return {
        "tracker": tracker,
        "objective": tuned.get("objective"),
        "gains": tuned.get("gains", {}),
        "at_bound": tuned.get("at_bound", {}),
        "replicates": len(reps),
        "objective_spread": _spread(reps),
        "evidence": [
            f"{sum(f in tuning_flags(r['history']) for r in reps)} of {len(reps)}: {f}"
            for f in flags
        ],
    }


def _cells(tracker, main, reps, conds, gains, scen, metric, margin):
    """The plugin's cells of one scenario, and every tracker's lost runs per axis."""
    from pathbench.studies.robust import lost_runs
    from pathbench.studies.verdicts import differs, resolution_of

    axes, keys = held_out_axes(main, reps, conds, gains, scen)
    if not keys or tracker not in set(axes[0].rows[0]["tracker"]):
        return [], pd.DataFrame()
    _, verdicts = robustness_table(axes, keys, metric, margin)
    nominal, tol = axes[0].rows[0], resolution_of(metric)
    out = []
    for key, (label, per) in zip(keys, verdicts.items(), strict=True):
        rows = nominal[
            (nominal["course"] == key["course"]) & (nominal["speed_kmh"] == key["speed_kmh"])
        ]
        values = judge(rows, metric, margin=margin).values
        mine = values.get(tracker, math.inf)
        others = {t: v for t, v in values.items() if t != tracker}
        best = min(others, key=lambda t: (others[t], t)) if others else "-"
        anyone = any(math.isfinite(v) for v in values.values())
        out.append(
            Cell(
                scen,
                label,
                metric,
                mine,
                best if math.isfinite(others.get(best, math.inf)) else "-",
                others.get(best, math.inf),
                1 + sum(differs(mine, v, margin, tol) for v in others.values()) if anyone else 0,
                len(values),
                {axis: v.label for axis, v in per.items()},
                outcome_of(per["overall"], tracker),
                outcome_of(per.get(TRUE_STATE, per["overall"]), tracker),
            )
        )
    return out, lost_runs(axes, keys, metric)


def _identity(ev: Evaluation) -> dict[str, Any]:
    from pathbench import __version__
    from pathbench.results.store import code_digest

    return {
        "tracker": ev.plugin.tracker,
        "plugin": str(ev.plugin.file),
        "plugin_digest": ev.plugin.digest,
        "suite": ev.suite.version,
        "suite_digest": ev.suite.digest,
        "suite_jobs_digest": ev.suite.jobs_digest,
        "pathbench": __version__,
        "code": code_digest(),
        "builtins": str(ev.builtins),
        "builtins_computed": ev.builtins_info.get("finished"),
        "builtins_reused": ev.reused,
        "results": str(ev.out),
    }


def _tuning(replicates: list[dict[str, Any]], tuned: dict[str, Any]) -> dict[str, Any]:
    """The plugin's tuned gains, every replicate's, and what their evaluations say."""
    return {
        "gains": tuned.get("gains", {}),
        "objective": tuned.get("objective"),
        "seed": tuned.get("seed"),
        "bounds": tuned.get("bounds", {}),
        "at_bound": tuned.get("at_bound", {}),
        "replicates": [
            {
                "seed": r["seed"],
                "gains": r["gains"],
                "objective": r["objective"],
                "evaluations": r["evaluations"],
                "at_bound": r["at_bound"],
                "evidence": tuning_flags(r["history"]),
            }
            for r in replicates
        ],
        "objective_spread": _spread(replicates),
    }


def _objective_ranking(tuned: dict[str, dict[str, Any]]) -> list[dict[str, Any]]:
    rows = [{"tracker": t, "objective": v.get("objective")} for t, v in tuned.items()]
    return sorted(rows, key=lambda r: (_j(r), r["tracker"]))


def _compute(main: pd.DataFrame, ev: Evaluation) -> list[dict[str, Any]]:
    """Each tracker's control-step time over the nominal held-out runs, cheapest first."""
    from pathbench.control.trackers import TRACKERS
    from pathbench.control.trackers.base import LawTracker

    rows = main[(main["split"] == "test") & (main["variant"] == "nominal")]
    names = {**_registered(ev.suite.study), ev.plugin.tracker: ev.plugin.tracker}
    out = []
    for trk, g in rows.groupby("tracker", sort=False):
        cls = TRACKERS.get(names.get(str(trk), str(trk)))
        # as loop_kernel.supported: a law tracker (built in or a plugin's) whose steer is
        # the law's runs its plain runs (these: true state, pathbench's bicycle) compiled
        compiled = issubclass(cls, LawTracker) and cls.steer is LawTracker.steer
        out.append(
            {
                "tracker": str(trk),
                "mean [µs]": 1e3 * float(np.nanmedian(g["ctrl_ms_mean"])),
                "p99 [µs]": 1e3 * float(np.nanmedian(g["ctrl_ms_p99"])),
                "loop": "compiled" if compiled else "Python",
                "runs": len(g),
            }
        )
    return sorted(out, key=lambda r: (r["loop"] != "compiled", r["p99 [µs]"]))


def _registered(study: Any) -> dict[str, str]:
    """Campaign label → registered tracker name of a study's contestants."""
    from pathbench.campaign.schema import contestant

    camp = study.campaign(study.train[:1])
    return {contestant(j): j.spec["tracker"]["name"] for j in camp.jobs}
