"""The robustness of each held-out verdict: the one tie rule (:mod:`pathbench.studies.verdicts`)
applied cell by cell along each axis a study measures, and the verdict that survives all.

The axes of a held-out cell (course, speed; one scenario):

* **nominal**: the tuned gains on the car they were tuned for, true state;
* **perturbed cars**: the order must hold on every plant variant (``study.uncertainty``);
* **replicates**: the cell judged with each tuning replicate's gains apart (every tracker's
  replicate *k* against the others' replicate *k*); a winner must win in every one, else the
  cell is a tie (if some tracker is best in all) or **optimiser-dependent**;
* each **condition** (``study.conditions``): the tuned gains on another plant model
  (CommonRoad's) or with an estimator instead of the true state, judged over its seeds.

The **overall** verdict names a winner only when every axis names the same one. When the
trackers best in each axis share at least one, the cell is a tie among all of them; when
they share none, the cell depends on the axis: **plant-dependent** (a plant model or the
perturbed cars disagree), **localisation-dependent**, **optimiser-dependent**, or ``depends
on: …`` naming the axes (separated by ``;``: an axis's name may hold a comma).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from pathbench.studies.verdicts import CellVerdict, judge

#: what a disagreement along one kind of axis is called
DEPENDENT = {
    "perturbed cars": "plant-dependent",
    "plant model": "plant-dependent",
    "localisation": "localisation-dependent",
    "replicates": "optimiser-dependent",
}


#: the column of the verdict that survives every axis with the true state
TRUE_STATE = "true state: all axes"


@dataclass(frozen=True)
class Verdict:
    """A verdict along one axis, or combined over several.

    Attributes
    ----------
    label : str
        ``stanley``, ``tie: lqr ≈ mpc``, ``optimiser-dependent``, ``incomplete: …``, …
    winner : str | None
    best : tuple of str
        The trackers in the best place (the winner alone, or every tracker of the tie).
    complete : bool
        False when some row was missing (then nothing is called).
    depends : tuple of str
        The axes whose best places share no tracker (then no tracker is best: ``best`` is
        every tracker best along one of them).
    """

    label: str
    winner: str | None = None
    best: tuple[str, ...] = ()
    complete: bool = True
    depends: tuple[str, ...] = ()

    @classmethod
    def of(cls, v: CellVerdict) -> Verdict:
        return cls(v.label, v.winner, tuple(v.tied), not v.missing)


@dataclass(frozen=True)
class Axis:
    """One axis: its name (a column of the table), its kind (a key of :data:`DEPENDENT`
    or ``nominal``) and its rows (each replicate's apart for ``replicates``)."""

    name: str
    kind: str
    rows: Sequence[pd.DataFrame] = field(default=())


def combine(verdicts: Mapping[str, Verdict], kinds: Mapping[str, str]) -> Verdict:
    """The verdict that survives every one of ``verdicts`` (axis → verdict; ``kinds``:
    axis → kind, which names a disagreement).

    >>> a, b = Verdict("lqr", "lqr", ("lqr",)), Verdict("mpc", "mpc", ("mpc",))
    >>> combine({"nominal": a, "EKF": a}, {"EKF": "localisation"}).label
    'lqr'
    >>> combine({"nominal": a, "EKF": Verdict("tie: mpc ≈ lqr", None, ("mpc", "lqr"))},
    ...         {"EKF": "localisation"}).label
    'tie: lqr ≈ mpc'
    >>> combine({"nominal": a, "MB": b}, {"nominal": "nominal", "MB": "plant model"}).label
    'plant-dependent'
    """
    if not verdicts:
        return Verdict("-", complete=False)
    lacking = [k for k, v in verdicts.items() if not v.complete]
    if lacking:
        return Verdict("incomplete: " + ", ".join(lacking), complete=False)
    blind = [k for k, v in verdicts.items() if not v.best and not v.depends]
    if blind and len(blind) < len(verdicts):
        # an axis where no tracker finished ranks nobody: judged on the others, and said
        rest = combine({k: v for k, v in verdicts.items() if k not in blind}, kinds)
        note = f" (none finished: {', '.join(blind)})"
        return dataclasses.replace(rest, label=rest.label + note)
    vs = list(verdicts.values())
    winners = {v.winner for v in vs}
    if len(winners) == 1 and None not in winners:
        w = vs[0].winner
        return Verdict(w or "-", w, (w,) if w else ())
    if any(not v.best for v in vs):
        return Verdict("none finished", None, ())
    common = set.intersection(*(set(v.best) for v in vs))
    union = tuple(dict.fromkeys(t for v in vs for t in v.best))
    dependent = [k for k, v in verdicts.items() if v.depends]
    if common and not dependent:
        return Verdict("tie: " + " ≈ ".join(union), None, union)
    ref = vs[0]
    off = [k for k, v in verdicts.items() if v.depends or not set(v.best) & set(ref.best)]
    off = off or list(verdicts)
    words = {DEPENDENT.get(kinds.get(k, ""), "") for k in off}
    if len(words) == 1 and "" not in words:
        return Verdict(words.pop(), None, union, depends=tuple(off))
    return Verdict("depends on: " + "; ".join(off), None, union, depends=tuple(off))


def replicate_rows(
    df: pd.DataFrame, gains: Mapping[str, Sequence[Mapping[str, float]]]
) -> list[pd.DataFrame]:
    """The rows of each replicate: for replicate *k*, every tracker's rows at its *k*-th
    gains (``gains``: tracker → one mapping per replicate); a tracker whose replicate lacks
    rows is left out of that replicate (the cell is then incomplete)."""
    n = max((len(g) for g in gains.values()), default=0)
    out = []
    for k in range(n):
        parts = []
        for trk, reps in gains.items():
            if k >= len(reps):
                continue
            mask = df["tracker"] == trk
            for name, v in reps[k].items():
                col = f"tracker.{name}"
                if col not in df:
                    mask &= False
                    continue
                mask &= np.isclose(df[col].to_numpy(float), float(v), rtol=1e-12, atol=0.0)
            parts.append(df[mask])
        out.append(pd.concat(parts) if parts else df.iloc[:0])
    return out


def held_out_rows(df: pd.DataFrame, scenario: str) -> pd.DataFrame:
    """The held-out (``split`` test) rows of one ``scenario`` of a study's metrics."""
    keep = (df["scenario"] == scenario) & (df["split"] == "test") & df["course"].notna()
    return df[keep]


def held_out_axes(
    main: pd.DataFrame,
    replicates: pd.DataFrame | None,
    conditions: Sequence[tuple[str, str, pd.DataFrame | None]],
    gains: Mapping[str, Sequence[Mapping[str, float]]],
    scenario: str,
) -> tuple[list[Axis], list[dict[str, object]]]:
    """Every axis a study measured of its held-out ``scenario`` cells, and the cells.

    ``main``: the study folder's metrics (columns ``split``, ``scenario``, ``variant``);
    ``replicates``: its ``replicates/`` folder's (None: not run); ``conditions``: (name,
    kind, metrics or None) of each condition folder; ``gains``: tracker → every replicate's
    gains. The tables of several folders (the built-ins' and a plugin's) may be
    concatenated first: the trackers' rows are all the axes need."""

    def test(df: pd.DataFrame) -> pd.DataFrame:
        return held_out_rows(df, scenario)

    rows = test(main)
    nominal = rows[rows["variant"] == "nominal"] if "variant" in rows else rows
    axes = [Axis("nominal", "nominal", [nominal])]
    if "variant" in rows and rows["variant"].nunique() > 1:
        axes.append(Axis("perturbed cars", "perturbed cars", [rows]))
    n_rep = max((len(g) for g in gains.values()), default=1)
    if replicates is not None and n_rep > 1:
        axes.append(
            Axis(f"replicates ({n_rep})", "replicates", replicate_rows(test(replicates), gains))
        )
    for name, kind, df in conditions:
        if df is not None:
            axes.append(Axis(name, kind, [test(df)]))
    cells: list[dict[str, object]] = [
        {"course": c, "speed_kmh": s}
        for c, s in dict.fromkeys(zip(nominal["course"], nominal["speed_kmh"], strict=True))
    ]
    return axes, cells


def in_cell(rows: pd.DataFrame, key: Mapping[str, object]) -> np.ndarray:
    """The rows of one cell (``key``: column → value), as a boolean mask."""
    mask = np.ones(len(rows), dtype=bool)
    for col, val in key.items():
        mask &= (rows[col] == val).to_numpy()
    return mask


def cell_label(key: Mapping[str, object]) -> str:
    """``figure_eight 15``: a cell's values, as the tables name it."""
    return " ".join(f"{v:g}" if isinstance(v, float) else str(v) for v in key.values())


def judge_axis(axis: Axis, cell_key: Mapping[str, object], metric: str, margin: float) -> Verdict:
    """One axis's verdict of one cell (``cell_key``: column → value)."""

    def pick(rows: pd.DataFrame) -> pd.DataFrame:
        return rows[in_cell(rows, cell_key)]

    trackers = tuple(dict.fromkeys(pick(axis.rows[0])["tracker"])) if axis.rows else ()
    per = []
    for rows in axis.rows:
        cell = pick(rows)
        lacking = [t for t in trackers if t not in set(cell["tracker"])]
        if lacking or not len(cell):
            return Verdict("incomplete: no " + ", ".join(lacking or ["rows"]), complete=False)
        per.append(Verdict.of(judge(cell, metric, margin=margin)))
    if len(per) == 1:
        return per[0]
    return combine({f"replicate {k + 1}": v for k, v in enumerate(per)},
                   {f"replicate {k + 1}": axis.kind for k in range(len(per))})  # fmt: skip


def robustness_table(
    axes: Sequence[Axis], cells: Sequence[Mapping[str, object]], metric: str, margin: float
) -> tuple[pd.DataFrame, dict[str, dict[str, Verdict]]]:
    """Per cell, each axis's verdict and the overall one (a table whose columns are the
    axes' names and ``overall``), and the verdicts themselves (cell label → axis → verdict).

    The first axis is the reference the disagreements are named against (the nominal). When
    the study has localisation axes and others, the verdict that survives every axis with
    the true state comes before the estimators' columns (:data:`TRUE_STATE`), so that the
    verdict with a perfect state and the one with an estimator are never one verdict."""
    axes = [a for a in axes if a.kind != "localisation"] + [
        a for a in axes if a.kind == "localisation"
    ]
    kinds = {a.name: a.kind for a in axes}
    true_state = [a.name for a in axes if a.kind != "localisation"]
    split = 1 < len(true_state) < len(axes)
    lines, verdicts = [], {}
    for key in cells:
        label = cell_label(key)
        per = {a.name: judge_axis(a, key, metric, margin) for a in axes}
        if split:  # the verdict with the true state, then the estimators' columns
            ts = combine({k: per[k] for k in true_state}, kinds)
            per = {**{k: per[k] for k in true_state}, TRUE_STATE: ts,
                   **{k: v for k, v in per.items() if k not in true_state}}  # fmt: skip
        per["overall"] = combine({k: v for k, v in per.items() if k != TRUE_STATE}, kinds)
        verdicts[label] = per
        lines.append({"cell": label, **{k: v.label for k, v in per.items()}})
    tbl = pd.DataFrame(lines)
    return (tbl.set_index("cell") if len(tbl) else tbl), verdicts


def axis_tally(
    verdicts: Mapping[str, Mapping[str, Verdict]], every: Sequence[str] = ()
) -> pd.DataFrame:
    """Per tracker and axis: ``wins / ties`` over the cells (the overall column last); a
    cell that depends on an axis is neither. ``every``: trackers to list even if best
    nowhere (``0 / 0``)."""
    trackers: dict[str, None] = dict.fromkeys(every)
    cols: dict[str, None] = {}
    for per in verdicts.values():
        for axis, v in per.items():
            cols.setdefault(axis)
            for t in v.best:
                trackers.setdefault(t)
    out = {}
    for t in trackers:
        row = {}
        for axis in cols:
            w = sum(per[axis].winner == t for per in verdicts.values() if axis in per)
            ti = sum(
                per[axis].winner is None and not per[axis].depends and t in per[axis].best
                for per in verdicts.values()
                if axis in per
            )
            row[axis] = f"{w} / {ti}"
        out[t] = row
    tbl = pd.DataFrame.from_dict(out, orient="index")
    if len(tbl):
        tbl.index.name = "tracker (wins / ties)"
        key = tbl["overall"].map(lambda s: tuple(-int(x) for x in s.split(" / ")))
        tbl = tbl.loc[key.sort_values(kind="stable").index]
    return tbl


def kendall_tau(a: Mapping[str, float], b: Mapping[str, float]) -> float:
    """Kendall's τ-b between two rankings given as tracker → value (lower is better; a run
    that did not finish, ∞, ranks last, tied with any other that did not).

    >>> kendall_tau({"a": 1, "b": 2, "c": 3}, {"a": 1.5, "b": 2.5, "c": 9})
    1.0
    >>> kendall_tau({"a": 1, "b": 2}, {"a": 2, "b": 1})
    -1.0
    """
    from scipy.stats import kendalltau

    keys = [k for k in a if k in b]
    if len(keys) < 2:
        return float("nan")

    def ranks(m: Mapping[str, float]) -> list[float]:
        x = np.array([m[k] for k in keys], dtype=float)
        return list(np.where(np.isfinite(x), x, np.inf))

    ra, rb = ranks(a), ranks(b)
    big = max([abs(v) for v in ra + rb if np.isfinite(v)], default=1.0) * 10 + 1
    res = kendalltau([v if np.isfinite(v) else big for v in ra],
                     [v if np.isfinite(v) else big for v in rb])  # fmt: skip
    return float(res.statistic)


def _order(values: Mapping[str, float]) -> str:
    """``a < b < c; not finished: d, e`` (best first)."""
    fin = [t for t, v in values.items() if np.isfinite(v)]
    lost = [t for t, v in values.items() if not np.isfinite(v)]
    return " < ".join(fin) + (f"; not finished: {', '.join(lost)}" if lost else "")


def transfer_table(
    ours: pd.DataFrame,
    theirs: pd.DataFrame,
    cells: Sequence[Mapping[str, object]],
    metric: str,
    margin: float,
    names: tuple[str, str] = ("bicycle", "MB"),
) -> pd.DataFrame:
    """Per cell, the ranking on the plant the trackers were tuned on (``ours``: its nominal
    rows) and on another (``theirs``), Kendall's τ between them over the trackers that
    finished on both (their number in brackets: shared failures would inflate τ), each
    plant's verdict, and whether the winner is the same (a winner that changes with the
    plant is ``plant-dependent``)."""
    lines = []
    for key in cells:
        label = cell_label(key)
        v = {}
        for side, rows in zip(names, (ours, theirs), strict=True):
            v[side] = judge(rows[in_cell(rows, key)], metric, margin=margin)
        a, b = v[names[0]], v[names[1]]
        if a.missing or b.missing:
            same = "incomplete"
        elif a.winner and a.winner == b.winner:
            same = "yes"
        elif a.winner is None and b.winner is None:
            same = "no winner on either"
        elif (a.winner or b.winner) in (a.tied if a.winner is None else b.tied):
            same = f"a tie on {names[0] if a.winner is None else names[1]}, not a contradiction"
        else:
            same = "no: plant-dependent"
        both = [t for t in a.values if np.isfinite(a.values[t]) and
                np.isfinite(b.values.get(t, np.inf))]  # fmt: skip
        tau = kendall_tau({t: a.values[t] for t in both}, {t: b.values[t] for t in both})
        lines.append(
            {
                "cell": label,
                f"order on {names[0]}": _order(a.values),
                f"order on {names[1]}": _order(b.values),
                "Kendall τ (both finished)": "-" if np.isnan(tau) else f"{tau:.2f} ({len(both)})",
                f"verdict on {names[0]}": a.label,
                f"verdict on {names[1]}": b.label,
                "same winner": same,
            }
        )
    tbl = pd.DataFrame(lines)
    return tbl.set_index("cell") if len(tbl) else tbl


def lost_runs(
    axes: Sequence[Axis], cells: Sequence[Mapping[str, object]], metric: str
) -> pd.DataFrame:
    """Per tracker and axis, the runs of ``cells`` that did not finish or never reached what
    ``metric`` measures (``lost / runs``): what a tie or a dependent verdict may hide."""
    out: dict[str, dict[str, str]] = {}
    for ax in axes:
        rows = pd.concat(list(ax.rows)) if ax.rows else pd.DataFrame()
        if not len(rows):
            continue
        mask = np.zeros(len(rows), dtype=bool)
        for key in cells:
            mask |= in_cell(rows, key)
        rows = rows[mask]
        bad = (rows["status"] != "ok") | rows[metric].isna()
        for trk, g in bad.groupby(rows["tracker"], sort=False):
            out.setdefault(str(trk), {})[ax.name] = f"{int(g.sum())} / {len(g)}"
    tbl = pd.DataFrame.from_dict(out, orient="index")
    if len(tbl):
        tbl.index.name = "tracker (lost / runs)"
    return tbl
