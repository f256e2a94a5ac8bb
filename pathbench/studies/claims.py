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
    In every cell, ``tracker`` beats each of ``than`` by more than the tie margin.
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
must be smaller by more than the tie margin)
    The change of the metric (max/min of the best-gain values) across the ``across``
    cells is smaller for ``tracker`` than for each of ``than``. ``floor`` (default 0)
    is the smallest value counted (a perfect run would make any ratio infinite).
``fails_in: {condition: diverged|not_settled|{metric, above}, quantifier: all|any}``
    The selected runs fail in the given way (all of them, or at least one).
``not_testable: {why}``
    Stated for the record; verdict *not testable here*.

The words that compare trackers take ``by: speed_controller`` to compare speed
controllers (or any other column) instead.

Every word but ``best_in`` reads the nominal runs only (column ``variant``, where a
study has it); ``best_in`` also reads the plant variants, which decide its ties.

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
from pathbench.studies.verdicts import MARGIN, best_gain, judge

HOLDS, PARTLY, NOT, UNTESTABLE = "holds", "partly", "does not hold", "not testable here"
COMMON = ("id", "quote", "reason", "caveat", "where")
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
    wins, ties, blind, parts = 0, 0, 0, []
    cells = _cells(rows, per)
    for key, g in cells:
        if trk not in set(g["tracker"]):
            raise _Untestable(f"no {trk} runs in {_cell_name(key)}")
        v = judge(g, metric, margin=margin)
        if _all_tie(v):
            blind += 1  # no tracker can be told from another here: says nothing either way
            continue
        wins += v.winner == trk
        ties += v.winner is None and trk in v.tied
        if v.winner != trk:
            parts.append(f"{_cell_name(key)}: {v.label}")
    n = len(cells) - blind
    if not n:
        raise _Untestable("every tracker ties in every cell")
    verdict = HOLDS if wins == n else (PARTLY if wins + ties else NOT)
    word = "highest" if a.get("order", "lowest") == "highest" else "best"
    text = f"{trk} {word} in {wins} of {n} cells" + (f", tied in {ties}" if ties else "")
    if blind:
        text += f" ({blind} cell{'s' if blind > 1 else ''} where all tie not counted)"
    return verdict, text + ("; " + "; ".join(parts[:6]) if parts else "")


def _all_tie(v: Any) -> bool:
    """Every tracker of the cell shares the best place."""
    return v.winner is None and len(v.tied) > 1 and len(v.tied) == len(v.values)


def _better_than(df: pd.DataFrame, a: dict[str, Any], margin: float) -> tuple[str, str]:
    per = list(a.get("per", []))
    metric, trk, than = a["metric"], a["tracker"], list(a["than"])
    rows = best_gain(df, metric, per)
    hits = total = blind = 0
    parts = []
    for key, g in _cells(rows, per):
        if _all_tie(judge(g, metric, margin=margin)):
            blind += 1
            continue
        nom = g[g["variant"] == "nominal"] if "variant" in g else g
        vals = {t: float(np.min(_values(s, metric))) for t, s in nom.groupby("tracker")}
        if trk not in vals:
            raise _Untestable(f"no {trk} runs in {_cell_name(key)}")
        for o in than:
            if o not in vals:
                continue
            total += 1
            ok = vals[trk] < vals[o] * (1 - margin) or (
                math.isfinite(vals[trk]) and not math.isfinite(vals[o])
            )
            hits += ok
            if not ok:
                parts.append(f"{_cell_name(key)} vs {o}: {_fmt(vals[trk])} vs {_fmt(vals[o])}")
    if not total and blind:  # every cell a tie: not better anywhere
        return NOT, f"all {blind} cell{'s' if blind > 1 else ''} tie within the tie margin"
    if not total:
        raise _Untestable(f"none of {', '.join(than)} in these runs")
    skip = f" ({blind} cell{'s' if blind > 1 else ''} where all tie not counted)" if blind else ""
    return _quantify(hits, total), (
        f"better in {hits} of {total} comparisons{skip}"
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
    rows = best_gain(df, a["metric"], across)
    if "variant" in rows:
        rows = rows[rows["variant"] == "nominal"]
    floor = float(a.get("floor", 0.0))
    change = {str(t): _ratio(_values(g, a["metric"]), floor) for t, g in rows.groupby("tracker")}
    trk = a["tracker"]
    others = [o for o in a["than"] if o in change]
    if trk not in change or not others:
        raise _Untestable(f"needs {trk} and at least one of {', '.join(a['than'])}")
    # the change is max/min − 1; it must be smaller by more than the tie margin (a change
    # of 0.16 against 0.20 counts, one of 0.195 against 0.20 is a tie)
    hits = sum(change[trk] - 1.0 < (1.0 - margin) * (change[o] - 1.0) for o in others)
    text = ", ".join(f"{t} {_fmt(change[t])}×" for t in sorted(change, key=lambda t: change[t]))
    return _quantify(hits, len(others)), f"max/min across {' × '.join(across)}: {text}"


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
            if c.word != "best_in" and "variant" in rows:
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
