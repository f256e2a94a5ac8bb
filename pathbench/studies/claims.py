"""Claims: checkable statements over a results table, and their verdicts.

A claims file (YAML) lists claims; each has an ``id``, a short ``quote`` of what is
claimed, an optional ``reason`` (the known reason, shown when it does not hold), an
optional ``caveat`` (shown whatever the verdict), an optional ``where`` filter
(``{column: value or [values]}`` over the metrics table, e.g.
``{course: circle, speed_kmh: 35, scenario: tracking}``), and exactly one *word* of the
grammar:

``best_in: {tracker, metric, per: [cols], order: lowest|highest}``
    In every cell (the ``per`` columns), ``tracker`` is best (each tracker at its best
    gain in the cell), by the tie rule of :mod:`pathbench.studies.verdicts`.
``better_than: {tracker, than: [trackers], metric, per}``
    In every cell, ``tracker`` beats each of ``than`` by the tie rule of
    :mod:`pathbench.studies.verdicts` applied to the two (medians over seeds, the margin
    and the metric's resolution, every plant variant).
``within_range: {metric, range: [lo, hi], abs: false}``
    Every selected run's value lies in ``[lo, hi]``.
``monotonic_in: {metric, along: col, direction: increasing|decreasing, per, abs}``
    In every cell, the metric changes monotonically along ``along`` (e.g. a gain).
``similar_across: {metric, along: col, factor, per, abs}``
    In every cell, the largest value along ``along`` is at most ``factor`` times the
    smallest (e.g. "results similar for all k").
``more_sensitive_than: {tracker, than, metric, per, floor}``
    Sensitivity to the gains (max/min of the metric over the tracker's gain grid, the
    median over cells) is larger for ``tracker`` than for each of ``than``.
``less_change_than: {tracker, than, metric, across: [cols], floor}`` (the change, max/min − 1,
must be smaller by more than the tie margin, on the nominal plant and on every variant; a
cell the tracker did not finish makes its change unbounded)
    The change of the metric (max/min of the best-gain values, medians over seeds) across
    the ``across`` cells is smaller for ``tracker`` than for each of ``than``. ``floor``
    (default: the metric's resolution) is the smallest value counted (a perfect run would
    make any ratio infinite).
``fails_in: {condition: diverged|not_settled|{metric, above}, quantifier: all|any}``
    The selected runs fail in the given way (all of them, or at least one).
``not_testable: {why}``
    Stated for the record; verdict *not testable here*.

The words that compare trackers take ``by: speed_controller`` to compare speed
controllers (or any other column) instead.

``best_in``, ``better_than`` and ``less_change_than`` read the plant variants too (column
``variant``, where a study has it), which decide their ties; the other words read the
nominal runs. On a study's results (column ``split``) every claim is judged on the held-out
cells only (``split: test``) unless its ``where`` names ``split``: the training cells are
where the gains were tuned. A cell some tracker lacks a variant or seed of is
*incomplete*: not judged, and named in the numbers.

Verdicts: **holds**, **partly** (true in some cells or for some of ``than``), **does not
hold**, **not testable here** (the folder lacks the runs). A claim with an unknown word,
key or metric is refused with ``file:line: key`` when the file is loaded.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path as FsPath
from typing import Any

import numpy as np
import pandas as pd

from pathbench.core import yamlio
from pathbench.core.registry import suggest
from pathbench.core.yamlio import error
from pathbench.studies.verdicts import MARGIN, best_gain, judge, resolution_of

HOLDS, PARTLY, NOT, UNTESTABLE = "holds", "partly", "does not hold", "not testable here"
COMMON = ("id", "quote", "reason", "caveat", "where")
#: the words whose ties the plant variants decide (the others read the nominal runs)
VARIANT_WORDS = ("best_in", "better_than", "less_change_than")
#: every word and the keys it takes (the first ones required)
WORDS: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    "best_in": (("tracker", "metric"), ("per", "order", "by")),
    "better_than": (("tracker", "than", "metric"), ("per", "by")),
    "within_range": (("metric", "range"), ("abs",)),
    "monotonic_in": (("metric", "along", "direction"), ("per", "abs")),
    "similar_across": (("metric", "along", "factor"), ("per", "abs")),
    "more_sensitive_than": (("tracker", "than", "metric"), ("per", "by", "floor")),
    "less_change_than": (("tracker", "than", "metric", "across"), ("by", "floor")),
    "fails_in": (("condition",), ("quantifier",)),
    "not_testable": (("why",), ()),
}


@dataclass(frozen=True)
class Claim:
    """One loaded claim."""

    id: str
    quote: str
    word: str
    args: dict[str, Any]
    where: dict[str, Any]
    reason: str = ""
    caveat: str = ""


@dataclass(frozen=True)
class Verdict:
    """A claim's verdict and the numbers behind it."""

    claim: Claim
    verdict: str
    numbers: str


def load_claims(path: str | FsPath) -> list[Claim]:
    """Load and check a claims file.

    Raises
    ------
    ConfigError
        An unknown word, key or metric, or a missing key, with ``file:line: key``.
    """
    from pathbench.sim.metrics import METRICS

    raw = yamlio.load(FsPath(path))
    items = raw.get("claims") if isinstance(raw, dict) else None
    if not isinstance(items, list):
        raise error("a claims file is a mapping with a list 'claims'", file=str(path), line=1)
    out = []
    for i, c in enumerate(items):
        key = f"claims[{i}]"
        if not isinstance(c, dict):
            raise error("expected a mapping (id, quote, a grammar word)", items, i, key=key)
        words = [k for k in c if k not in COMMON]
        for k in words:
            if k not in WORDS:
                raise error(
                    "unknown grammar word",
                    c,
                    k,
                    key=f"{key}.{k}",
                    hint=suggest(str(k), list(WORDS)),
                )
        if len(words) != 1:
            raise error(f"give exactly one grammar word ({', '.join(WORDS)})", items, i, key=key)
        for need in ("id", "quote"):
            if need not in c:
                raise error(f"missing required key '{need}'", items, i, key=key)
        word = words[0]
        args = c[word]
        if not isinstance(args, dict):
            raise error("expected a mapping", c, word, key=f"{key}.{word}")
        required, optional = WORDS[word]
        for k in args:
            if k not in required + optional:
                raise error(
                    "unknown key",
                    args,
                    k,
                    key=f"{key}.{word}.{k}",
                    hint=suggest(str(k), list(required + optional)),
                )
        for k in required:
            if k not in args:
                raise error(f"missing required key '{k}'", c, word, key=f"{key}.{word}")
        metrics = [args["metric"]] if "metric" in args else []
        cond = args.get("condition")
        if isinstance(cond, dict) and "metric" in cond:
            metrics.append(cond["metric"])
        for m in metrics:
            if m not in METRICS:
                raise error(
                    f"unknown metric '{m}'",
                    args,
                    "metric",
                    key=f"{key}.{word}.metric",
                    hint=suggest(str(m), METRICS.names()),
                )
        where = c.get("where") or {}
        if not isinstance(where, dict):
            raise error("expected a mapping {column: value}", c, "where", key=f"{key}.where")
        out.append(
            Claim(
                str(c["id"]),
                str(c["quote"]),
                word,
                dict(args),
                dict(where),
                str(c.get("reason", "")),
                str(c.get("caveat", "")),
            )
        )
    return out


# --------------------------------------------------------------------------- evaluation
class _Untestable(Exception):
    pass


def _select(df: pd.DataFrame, where: dict[str, Any]) -> pd.DataFrame:
    out = df
    for col, want in where.items():
        if col not in out:
            raise _Untestable(f"no column '{col}' in these results")
        vals = want if isinstance(want, list) else [want]
        mask = np.zeros(len(out), dtype=bool)
        for v in vals:
            if isinstance(v, int | float) and not isinstance(v, bool):
                mask |= np.isclose(pd.to_numeric(out[col], errors="coerce"), float(v))
            else:
                mask |= (out[col].astype(str) == str(v)).to_numpy()
        out = out[mask]
    if not len(out):
        raise _Untestable("no runs match " + ", ".join(f"{k}={v}" for k, v in where.items()))
    return out


def _values(rows: pd.DataFrame, metric: str, use_abs: bool = False) -> np.ndarray:
    v = np.where(rows["status"] == "ok", rows[metric].to_numpy(dtype=float), np.inf)
    return np.abs(v) if use_abs else v


def _cells(rows: pd.DataFrame, per: list[str]) -> list[tuple[Any, pd.DataFrame]]:
    for c in per:
        if c not in rows:
            raise _Untestable(f"no column '{c}' in these results")
    if not per:
        return [((), rows)]
    return list(rows.groupby(per, sort=False, dropna=False))


def _cell_name(key: Any) -> str:
    key = key if isinstance(key, tuple) else (key,)
    return " ".join(f"{k:g}" if isinstance(k, float) else str(k) for k in key) or "all"


def _quantify(hits: int, total: int) -> str:
    return HOLDS if hits == total else (NOT if hits == 0 else PARTLY)


def _best_in(df: pd.DataFrame, a: dict[str, Any], margin: float) -> tuple[str, str]:
    per = list(a.get("per", []))
    metric, trk = a["metric"], a["tracker"]
    rows = best_gain(df, metric, per)
    if a.get("order", "lowest") == "highest":
        rows = rows.assign(**{metric: -rows[metric]})
    wins, ties, blind, parts, incomplete = 0, 0, 0, [], []
    cells = _cells(rows, per)
    for key, g in cells:
        if trk not in set(g["tracker"]):
            raise _Untestable(f"no {trk} runs in {_cell_name(key)}")
        v = judge(g, metric, margin=margin)
        if v.missing:
            incomplete.append(f"{_cell_name(key)} ({v.label})")
            continue
        if _all_tie(v):
            blind += 1  # no tracker can be told from another here: says nothing either way
            continue
        wins += v.winner == trk
        ties += v.winner is None and trk in v.tied
        if v.winner != trk:
            parts.append(f"{_cell_name(key)}: {v.label}")
    n = len(cells) - blind - len(incomplete)
    if not n:
        raise _Untestable(
            "every tracker ties in every cell" if not incomplete else _incomplete(incomplete)
        )
    verdict = HOLDS if wins == n else (PARTLY if wins + ties else NOT)
    if incomplete and verdict == HOLDS:
        verdict = PARTLY  # not shown where rows are missing
    word = "highest" if a.get("order", "lowest") == "highest" else "best"
    text = f"{trk} {word} in {wins} of {n} cells" + (f", tied in {ties}" if ties else "")
    if blind:
        text += f" ({blind} cell{'s' if blind > 1 else ''} where all tie not counted)"
    if incomplete:
        text += f"; {_incomplete(incomplete)}"
    return verdict, text + ("; " + "; ".join(parts[:6]) if parts else "")


def _incomplete(cells: list[str]) -> str:
    return f"{len(cells)} incomplete cell{'s' if len(cells) > 1 else ''} not judged: " + (
        "; ".join(cells[:3])
    )


def _all_tie(v: Any) -> bool:
    """Every tracker of the cell shares the best place."""
    return v.winner is None and len(v.tied) > 1 and len(v.tied) == len(v.values)


def _better_than(df: pd.DataFrame, a: dict[str, Any], margin: float) -> tuple[str, str]:
    """Each comparison is the tie rule's verdict on the pair alone (:func:`judge` on the
    two trackers' rows: medians over seeds, margin and resolution, every variant)."""
    per = list(a.get("per", []))
    metric, trk, than = a["metric"], a["tracker"], list(a["than"])
    rows = best_gain(df, metric, per)
    hits = total = 0
    parts, incomplete = [], []
    for key, g in _cells(rows, per):
        present = set(map(str, g["tracker"]))
        if trk not in present:
            raise _Untestable(f"no {trk} runs in {_cell_name(key)}")
        for o in than:
            if o not in present:
                continue
            v = judge(g[g["tracker"].isin([trk, o])], metric, margin=margin)
            if v.missing:
                incomplete.append(f"{_cell_name(key)} vs {o} ({v.label})")
                continue
            total += 1
            ok = v.winner == trk
            hits += ok
            if not ok:
                vals = " vs ".join(_fmt(v.values[t]) for t in (trk, o) if t in v.values)
                parts.append(f"{_cell_name(key)} vs {o}: {v.label} ({vals})")
    if not total:
        if incomplete:
            raise _Untestable(_incomplete(incomplete))
        raise _Untestable(f"none of {', '.join(than)} in these runs")
    verdict = _quantify(hits, total)
    if incomplete and verdict == HOLDS:
        verdict = PARTLY
    more = f"; {_incomplete(incomplete)}" if incomplete else ""
    return verdict, (
        f"better in {hits} of {total} comparisons{more}"
        + ("; not: " + "; ".join(parts[:5]) if parts else "")
    )


def _within_range(df: pd.DataFrame, a: dict[str, Any], margin: float) -> tuple[str, str]:
    lo, hi = (float(x) for x in a["range"])
    v = _values(df, a["metric"], bool(a.get("abs", False)))
    inside = int(np.sum((v >= lo) & (v <= hi)))
    fin = v[np.isfinite(v)]
    seen = f"{_fmt(fin.min())} to {_fmt(fin.max())}" if len(fin) else "no finished run"
    return _quantify(inside, len(v)), f"{inside} of {len(v)} runs in [{lo:g}, {hi:g}]; seen {seen}"


def _monotonic_in(df: pd.DataFrame, a: dict[str, Any], margin: float) -> tuple[str, str]:
    per, along = list(a.get("per", [])), a["along"]
    if along not in df or df[along].nunique() < 2:
        raise _Untestable(f"'{along}' takes fewer than two values here")
    sign = 1.0 if a["direction"] == "increasing" else -1.0
    if not along.startswith("tracker."):  # e.g. along speed: each tracker at its best gain
        df = best_gain(df, a["metric"], [*per, along])
    hits, cells, parts = 0, _cells(df, per), []
    for key, g in cells:
        g = g.sort_values(along)
        v = _values(g, a["metric"], bool(a.get("abs", False)))
        ok = bool(np.all(sign * np.diff(v) >= 0)) if np.all(np.isfinite(v)) else False
        hits += ok
        parts.append(f"{_cell_name(key)}: " + " → ".join(_fmt(x) for x in v))
    return _quantify(hits, len(cells)), f"monotonic in {hits} of {len(cells)} cells; " + "; ".join(
        parts[:4]
    )


def _similar(df: pd.DataFrame, a: dict[str, Any], margin: float) -> tuple[str, str]:
    per, along = list(a.get("per", [])), a["along"]
    if along not in df or df[along].nunique() < 2:
        raise _Untestable(f"'{along}' takes fewer than two values here")
    hits, cells, parts = 0, _cells(df, per), []
    for key, g in cells:
        r = _ratio(_values(g, a["metric"], bool(a.get("abs", False))))
        hits += r <= float(a["factor"])
        parts.append(f"{_cell_name(key)}: max/min {_fmt(r)}")
    return _quantify(hits, len(cells)), (
        f"within ×{a['factor']:g} in {hits} of {len(cells)} cells; " + "; ".join(parts[:4])
    )


def _ratio(v: np.ndarray, floor: float = 0.0) -> float:
    v = np.maximum(v[np.isfinite(v)], floor)
    if len(v) < 2:
        return math.nan  # one value: no spread to measure
    return math.inf if v.min() <= 0 else float(v.max() / v.min())


def _more_sensitive(df: pd.DataFrame, a: dict[str, Any], margin: float) -> tuple[str, str]:
    per = list(a.get("per", []))
    sens: dict[str, float] = {}
    for t, g in df.groupby("tracker"):
        r = [_ratio(_values(c, a["metric"]), float(a.get("floor", 0.0))) for _, c in _cells(g, per)]
        r = [x for x in r if not math.isnan(x)]
        if r:
            sens[str(t)] = float(np.median(r))
    trk = a["tracker"]
    others = [o for o in a["than"] if o in sens]
    if trk not in sens or not others:
        raise _Untestable("needs several gains of each tracker per cell")
    hits = sum(sens[trk] > sens[o] for o in others)
    text = ", ".join(f"{t} {_fmt(sens[t])}×" for t in sorted(sens, key=lambda t: -sens[t]))
    return _quantify(hits, len(others)), f"median max/min over the gains: {text}"


def _less_change(df: pd.DataFrame, a: dict[str, Any], margin: float) -> tuple[str, str]:
    across = list(a["across"])
    metric = a["metric"]
    rows = best_gain(df, metric, across)
    floor = float(a.get("floor", resolution_of(metric)))
    kinds = list(dict.fromkeys(rows["variant"])) if "variant" in rows else [None]
    change: dict[Any, dict[str, float]] = {}
    for k in kinds:
        sub = rows if k is None else rows[rows["variant"] == k]
        med = sub.groupby([*across, "tracker"], sort=False, dropna=False)
        cell = {key: float(np.median(_values(g, metric))) for key, g in med}
        per_t: dict[str, list[float]] = {}
        for key, v in cell.items():
            per_t.setdefault(str(key[-1]), []).append(v)
        # a cell the tracker did not finish is an unbounded change, not a cell left out
        change[k] = {
            t: _ratio(np.array(v), floor) if np.all(np.isfinite(v)) else math.inf
            for t, v in per_t.items()
        }
    nominal = change["nominal"] if "nominal" in change else change[kinds[0]]
    trk = a["tracker"]
    others = [o for o in a["than"] if o in nominal]
    if trk not in nominal or not others:
        raise _Untestable(f"needs {trk} and at least one of {', '.join(a['than'])}")

    def smaller(c: dict[str, float], o: str) -> bool:
        # the change is max/min − 1; it must be smaller by more than the tie margin (a
        # change of 0.16 against 0.20 counts, one of 0.195 against 0.20 is a tie)
        return trk in c and o in c and c[trk] - 1.0 < (1.0 - margin) * (c[o] - 1.0)

    hits = sum(all(smaller(c, o) for c in change.values()) for o in others)
    text = ", ".join(
        f"{t} {_fmt(nominal[t])}×" if math.isfinite(nominal[t]) else f"{t} did not finish a cell"
        for t in sorted(nominal, key=lambda t: nominal[t])
    )
    where = f", on the nominal plant and {len(kinds) - 1} variants" if len(kinds) > 1 else ""
    return _quantify(hits, len(others)), f"max/min across {' × '.join(across)}{where}: {text}"


def _fails_in(df: pd.DataFrame, a: dict[str, Any], margin: float) -> tuple[str, str]:
    cond = a["condition"]
    if cond == "diverged":
        hit = (df["status"] != "ok").to_numpy()
    elif cond == "not_settled":
        hit = ((df["status"] != "ok") | df["settle_distance"].isna()).to_numpy()
    elif isinstance(cond, dict) and {"metric", "above"} <= set(cond):
        v = _values(df, cond["metric"])
        hit = ~(v <= float(cond["above"]))
    else:
        raise _Untestable(f"unknown condition {cond!r}")
    n = int(hit.sum())
    if a.get("quantifier", "all") == "any":
        verdict = HOLDS if n else NOT
    else:
        verdict = _quantify(n, len(hit))
    return verdict, f"{n} of {len(hit)} runs"


_EVAL: dict[str, Callable[[pd.DataFrame, dict[str, Any], float], tuple[str, str]]] = {
    "best_in": _best_in,
    "better_than": _better_than,
    "within_range": _within_range,
    "monotonic_in": _monotonic_in,
    "similar_across": _similar,
    "more_sensitive_than": _more_sensitive,
    "less_change_than": _less_change,
    "fails_in": _fails_in,
}


def evaluate(claims: list[Claim], df: pd.DataFrame, margin: float = MARGIN) -> list[Verdict]:
    """The verdict of every claim over the metrics table ``df``."""
    out = []
    for c in claims:
        if c.word == "not_testable":
            out.append(Verdict(c, UNTESTABLE, str(c.args["why"])))
            continue
        try:
            rows = _select(df, c.where)
            if "split" in rows and "split" not in c.where:
                rows = rows[rows["split"] == "test"]  # held-out cells only
                if not len(rows):
                    raise _Untestable("no held-out (split: test) runs match")
            if c.word not in VARIANT_WORDS and "variant" in rows:
                rows = rows[rows["variant"] == "nominal"]
            by = c.args.get("by", "tracker")
            if by != "tracker":
                if by not in rows:
                    raise _Untestable(f"no column '{by}' in these results")
                rows = rows.drop(columns=["tracker"], errors="ignore").rename(
                    columns={by: "tracker"}
                )
            for key in ("per", "across"):
                for col in c.args.get(key, []):
                    if col not in rows:
                        raise _Untestable(f"no column '{col}' in these results")
            verdict, numbers = _EVAL[c.word](rows, c.args, margin)
        except _Untestable as exc:
            verdict, numbers = UNTESTABLE, str(exc)
        out.append(Verdict(c, verdict, numbers))
    return out


def _fmt(x: float) -> str:
    if not math.isfinite(x):
        return "did not finish" if x > 0 else "-"
    return f"{x:.3g}"
