"""Who wins a cell, and when it is a tie: the one rule every ranking, finding and claim uses.

A *cell* is one run condition (course, speed, scenario, …); in it each tracker has a
value of the ranking metric (lower is better; a run that did not finish is infinitely
bad). Two values *differ* only when their difference exceeds both the relative ``margin``
(default 5 % of the better one) and the metric's **resolution** (an absolute tolerance in
its unit, declared with the metric: 1 mm for the cross-track errors, the tuning
objective's floor; :attr:`pathbench.sim.metric_base.Metric.resolution`). The best tracker A
*wins* the cell against the runner-up B only when

1. A's nominal value differs from B's, and
2. the order holds under the study's uncertainty:

   * **deterministic runs with perturbations** (plant variants such as cornering
     stiffness ×0.9/×1.1, mass +10 %): A's value differs from B's, in A's favour, in the
     nominal run *and* in every variant (a lead below the margin or the resolution in
     one variant is no lead);
   * **stochastic runs** (several seeds): the bootstrap 95 % intervals of the two
     medians do not overlap (2,000 resamples, seeded, so the verdict is reproducible);
   * deterministic runs without perturbations: the nominal difference alone (and the
     verdict says that no uncertainty was measured).

Otherwise the cell is a **tie** between A and every tracker it does not beat in that
sense: ``tie: A ≈ B``. A cell where some tracker lacks a variant (or a seed) that another
has is not judged: it is **incomplete** (:attr:`CellVerdict.missing` names the rows), never
silently ranked on what is there.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

#: relative margin below which two trackers tie
MARGIN = 0.05
BOOTSTRAP = 2000


@dataclass(frozen=True)
class CellVerdict:
    """The verdict of one cell.

    Attributes
    ----------
    winner : str | None
        The tracker that wins, None for a tie (or if no tracker finished).
    tied : list of str
        The trackers that share the best place (just the winner if there is one).
    values : dict
        tracker → nominal value (the median over seeds for stochastic runs; ∞ if it
        did not finish), best first.
    margin : float
        ``(runner-up − best) / best`` of the nominal values (∞ if only one finished).
    basis : str
        What the order was tested against: ``variants`` (n), ``seeds`` (n) or ``margin``.
    intervals : dict
        tracker → bootstrap 95 % interval of its median (stochastic runs).
    tolerance : float
        The absolute tolerance applied (the metric's resolution) [its unit].
    missing : tuple of str
        ``tracker/variant`` (or ``tracker/seed n``) rows the cell lacks: then it is not
        judged (no winner, nobody tied).
    """

    winner: str | None
    tied: list[str]
    values: dict[str, float]
    margin: float
    basis: str
    intervals: dict[str, tuple[float, float]] = field(default_factory=dict)
    tolerance: float = 0.0
    missing: tuple[str, ...] = ()

    @property
    def label(self) -> str:
        """``stanley`` or ``tie: lqr ≈ stanley``, ``none finished`` or ``incomplete: …``."""
        if self.missing:
            more = f" (+{len(self.missing) - 3})" if len(self.missing) > 3 else ""
            return "incomplete: no " + ", ".join(self.missing[:3]) + more
        if not self.tied:
            return "none finished"
        if self.winner is not None:
            return self.winner
        return "tie: " + " ≈ ".join(self.tied)


def _value(status: pd.Series, v: pd.Series) -> np.ndarray:
    a = np.where(status.to_numpy() == "ok", v.to_numpy(dtype=float), np.inf)
    return np.where(np.isnan(a), np.inf, a)


def best_gain(rows: pd.DataFrame, metric: str, per: list[str]) -> pd.DataFrame:
    """Each tracker's runs at its best gain per cell (the ``per`` columns): the gain with
    the lowest median nominal ``metric``, with every seed and plant variant of that gain."""
    if not len(rows):
        return rows
    gains = [c for c in rows.columns if c.startswith("tracker.")]
    gkey = pd.Series(
        [repr(t) for t in rows[gains].itertuples(index=False, name=None)],
        index=rows.index,
        dtype=object,
    )
    rows = rows.assign(_gain=gkey)
    nominal = rows[rows["variant"] == "nominal"] if "variant" in rows else rows
    keep = set()
    for key, g in nominal.groupby([*per, "tracker"], dropna=False, sort=False):
        med = {k: float(np.median(_value(s["status"], s[metric]))) for k, s in g.groupby("_gain")}
        best = min(med, key=lambda k: (med[k], k))
        keep.add((*(key if isinstance(key, tuple) else (key,)), best))
    cols = [*per, "tracker", "_gain"]
    mask = [tuple(r) in keep for r in rows[cols].itertuples(index=False, name=None)]
    return rows[mask].drop(columns="_gain")


def resolution_of(metric: str) -> float:
    """The metric's declared resolution [its unit]; 0 for a column that is no metric."""
    from pathbench.sim.metrics import METRICS

    return METRICS.get(metric).resolution if metric in METRICS else 0.0


def differs(worse: float, better: float, margin: float, tolerance: float) -> bool:
    """Whether ``worse`` is worse than ``better`` by more than the relative ``margin`` of
    ``better`` *and* by more than ``tolerance`` (two runs that did not finish do not differ;
    a finished run differs from one that did not).

    >>> differs(0.0094, 0.0024, 0.05, 1e-3), differs(0.00094, 0.00024, 0.05, 1e-3)
    (True, False)
    >>> differs(1e-15, 0.0, 0.05, 0.0), differs(1e-15, 0.0, 0.05, 1e-3)
    (True, False)
    """
    if math.isinf(worse) and math.isinf(better):
        return False
    if math.isinf(worse):
        return True
    d = worse - better
    return d > margin * abs(better) and d > tolerance


def median_interval(x: np.ndarray, seed: int = 0) -> tuple[float, float]:
    """Bootstrap 95 % interval of the median of ``x`` (percentile method). A seed that did
    not finish (∞) stays in the resamples, so a tracker that lost some seeds gets a wide
    interval (up to ∞), not none: its lost seeds widen the ties it is in.

    >>> median_interval(np.array([1.0, 1.1, 1.2, 1.3, np.inf]))[1]
    inf
    """
    x = np.asarray(x, dtype=float)
    if len(x) < 2:
        m = float(np.median(x)) if len(x) else math.inf
        return m, m
    if np.all(np.isinf(x)):
        return math.inf, math.inf
    rng = np.random.default_rng(seed)
    meds = np.median(rng.choice(x, size=(BOOTSTRAP, len(x)), replace=True), axis=1)
    if np.all(np.isfinite(x)):
        lo, hi = np.percentile(meds, [2.5, 97.5])
    else:  # order statistics: no interpolation towards ∞
        lo, hi = np.percentile(meds, [2.5, 97.5], method="inverted_cdf")
    return float(lo), float(hi)


def judge(
    cell: pd.DataFrame,
    metric: str,
    *,
    margin: float = MARGIN,
    tolerance: float | None = None,
    variant: str | None = "variant",
    seed: str | None = "seed",
    nominal: str = "nominal",
) -> CellVerdict:
    """The verdict of one cell (see the module docstring).

    Parameters
    ----------
    cell
        The runs of one cell: columns ``tracker``, ``status``, ``metric`` and, if the
        study has them, ``variant`` (``nominal`` for the unperturbed plant) and ``seed``.
    metric
        The column ranked (lower is better).
    margin
        Relative margin below which two values tie.
    tolerance
        Absolute difference [the metric's unit] below which two values tie (default: the
        metric's declared resolution, :func:`resolution_of`).
    variant, seed
        The columns of the plant variants and of the seeds (None: the cell has none).
    nominal
        The ``variant`` value of the unperturbed plant.

    Returns
    -------
    CellVerdict

    Examples
    --------
    LQR leads MPC by 20 % on the nominal car, but MPC leads on the softer one: a tie.
    Without the variant the nominal difference alone decides; a difference below the
    metric's resolution (1 mm for ``rms_cte``) is a tie whatever its ratio.

    >>> import pandas as pd
    >>> from pathbench.studies.verdicts import judge
    >>> cell = pd.DataFrame({"tracker": ["lqr", "mpc", "stanley"] * 2, "status": "ok",
    ...                      "rms_cte": [0.010, 0.012, 0.020, 0.011, 0.010, 0.030],
    ...                      "variant": ["nominal"] * 3 + ["soft"] * 3})
    >>> v = judge(cell, "rms_cte")
    >>> v.label, v.basis, round(v.margin, 3)
    ('tie: lqr ≈ mpc', 'variants (1)', 0.2)
    >>> judge(cell[cell["variant"] == "nominal"], "rms_cte").label
    'lqr'
    >>> sub_mm = pd.DataFrame({"tracker": ["mpc", "lqr"], "status": "ok",
    ...                        "rms_cte": [0.00024, 0.00094]})
    >>> judge(sub_mm, "rms_cte").label  # 291 % apart, but 0.7 mm
    'tie: mpc ≈ lqr'
    >>> judge(cell.drop(index=4), "rms_cte").label  # mpc's 'soft' row is missing
    'incomplete: no mpc/soft'
    """
    tol = resolution_of(metric) if tolerance is None else float(tolerance)
    has_var = variant is not None and variant in cell and cell[variant].nunique() > 1
    # a contestant whose rows carry no variant at all (a scored drive: one recorded run) is
    # judged on its nominal value; one that has some variants but not all is missing rows
    bare = (
        {str(t) for t, g in cell.groupby("tracker", sort=False) if g[variant].isna().all()}
        if has_var
        else set()
    )
    missing = _missing(cell, variant if has_var else None, seed, bare)
    nom = cell[(cell[variant] == nominal) | cell[variant].isna()] if has_var else cell
    n_seeds = int(nom[seed].nunique()) if seed is not None and seed in nom else 1
    vals: dict[str, float] = {}
    samples: dict[str, np.ndarray] = {}
    for trk, g in nom.groupby("tracker", sort=False):
        x = _value(g["status"], g[metric])
        samples[str(trk)] = x
        vals[str(trk)] = float(np.median(x)) if len(x) else math.inf
    order = sorted(vals, key=lambda t: (vals[t], t))
    values = {t: vals[t] for t in order}
    finished = [t for t in order if math.isfinite(vals[t])]
    if missing:
        return CellVerdict(None, [], values, math.nan, "incomplete", {}, tol, missing)
    if not finished:
        return CellVerdict(None, [], values, math.nan, "none finished", {}, tol)
    a = finished[0]
    va = vals[a]

    def rel(t: str) -> float:
        if va > 0:
            return (vals[t] - va) / va
        return 0.0 if vals[t] == va else math.inf

    m = rel(finished[1]) if len(finished) > 1 else math.inf
    near = {t for t in finished[1:] if not differs(vals[t], va, margin, tol)}
    intervals: dict[str, tuple[float, float]] = {}
    if has_var:
        basis = f"variants ({cell[variant].nunique() - 1})"
        per = {
            (str(t), v): float(np.median(_value(g["status"], g[metric])))
            for (t, v), g in cell.groupby(["tracker", variant], sort=False)
        }
        kinds = [v for v in cell[variant].dropna().unique() if v != nominal]
        if bare:
            basis += f"; {', '.join(sorted(bare))} nominal only"
        for t in finished[1:]:
            if t in bare or a in bare:
                continue
            # A must lead t by more than the margin and the resolution in every variant
            if any(not differs(per[(t, k)], per[(a, k)], margin, tol) for k in kinds):
                near.add(t)
    elif n_seeds > 1:
        basis = f"seeds ({n_seeds})"
        intervals = {t: median_interval(samples[t], seed=i) for i, t in enumerate(order)}
        hi_a = intervals[a][1]
        for t in finished[1:]:
            if intervals[t][0] <= hi_a:
                near.add(t)
    else:
        basis = "margin"
    tied = [a, *[t for t in finished[1:] if t in near]]
    winner = a if len(tied) == 1 else None
    return CellVerdict(winner, tied, values, m, basis, intervals, tol)


def _missing(
    cell: pd.DataFrame, variant: str | None, seed: str | None, bare: set[str]
) -> tuple[str, ...]:
    """``tracker/variant`` and ``tracker/seed n`` rows some tracker of the cell lacks that
    another has (then the cell cannot be judged); ``bare`` trackers have no variants, and a
    tracker whose rows carry no value of a column at all (a scored drive has no seed) is not
    missing any."""
    out: list[str] = []
    for col, fmt in ((variant, "{t}/{v}"), (seed if seed in cell else None, "{t}/seed {v}")):
        if col is None or col not in cell:
            continue
        none = {str(t) for t, g in cell.groupby("tracker", sort=False) if g[col].isna().all()}
        trackers = [t for t in dict.fromkeys(map(str, cell["tracker"])) if t not in bare | none]
        every = list(dict.fromkeys(cell[col].dropna()))
        have = {(str(t), v) for t, v in zip(cell["tracker"], cell[col], strict=True)}
        out += [fmt.format(t=t, v=v) for t in trackers for v in every if (t, v) not in have]
    return tuple(out)


def judge_cells(
    df: pd.DataFrame,
    metric: str,
    cells: Sequence[str],
    *,
    margin: float = MARGIN,
) -> dict[tuple, CellVerdict]:
    """:func:`judge` over every cell of ``df`` (grouped by the ``cells`` columns)."""
    out: dict[tuple, CellVerdict] = {}
    for key, g in df.groupby(list(cells), sort=False, dropna=False):
        k = key if isinstance(key, tuple) else (key,)
        out[k] = judge(g, metric, margin=margin)
    return out


def tally(verdicts: dict[tuple, CellVerdict]) -> pd.DataFrame:
    """Per tracker: cells won outright, cells shared in a tie, cells where it is not best."""
    rows: dict[str, dict[str, int]] = {}
    for v in verdicts.values():
        for t in v.values:
            r = rows.setdefault(t, {"wins": 0, "ties": 0, "cells": 0})
            r["cells"] += 1
            if v.winner == t:
                r["wins"] += 1
            elif t in v.tied:
                r["ties"] += 1
    out = pd.DataFrame.from_dict(rows, orient="index")
    if not len(out):
        return out
    out.index.name = "tracker"
    return out.sort_values(["wins", "ties"], ascending=False)
