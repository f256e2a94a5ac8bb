"""Robustness: how much each tracker degrades when the world departs from its design.

A *perturbation axis* is a campaign axis that changes the world but not the
controller: ``estimator``, ``plant.*``, ``sensors.*``, ``road.*`` and ``noise.*``.
Its *nominal* value is the neutral one when the campaign has it (``truth``, a scale
of 1, a delta, delay, disturbance or noise of 0), else its first value.

Every job is compared with its *nominal twin*: the job with the same tracker, gains,
course, speed, seed and so on, but every perturbation axis at its nominal value (a
nominal job that draws no random numbers exists once, for every seed).
The degradation of a job is ``metric(job) / metric(twin)``; a job that did not
finish (its twin did) degrades without bound. A tracker's robustness is judged by
how many perturbed runs it lost, then by its median degradation.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pandas as pd

PREFIXES = ("plant.", "sensors.", "road.", "noise.")
NEUTRAL_SCALE = ("_scale",)


def axis_columns(df: pd.DataFrame) -> list[str]:
    """The axis columns of a metrics table: those between ``id`` and ``status``."""
    cols = list(df.columns)
    return cols[cols.index("id") + 1 : cols.index("status")]


def perturbation_axes(df: pd.DataFrame) -> list[str]:
    """Perturbation axes of a metrics table that take more than one value."""
    cols = [c for c in df.columns if c == "estimator" or c.startswith(PREFIXES)]
    return [c for c in cols if df[c].dropna().nunique() > 1]


def nominal_value(df: pd.DataFrame, axis: str) -> Any:
    """The nominal value of a perturbation axis (see the module docstring)."""
    vals = list(dict.fromkeys(df[axis].dropna()))
    if axis == "estimator":
        neutral: Any = "truth"
    elif axis.endswith(NEUTRAL_SCALE):
        neutral = 1.0
    elif axis.startswith("sensors."):
        return vals[0] if vals else None
    else:
        neutral = 0.0
    return neutral if neutral in vals else (vals[0] if vals else None)


def nominal_mask(df: pd.DataFrame) -> pd.Series:
    """Rows whose every perturbation axis is at its nominal value (NaN counts as nominal:
    e.g. the sensor axes of jobs with the true state)."""
    mask = pd.Series(True, index=df.index)
    for ax in perturbation_axes(df):
        nom = nominal_value(df, ax)
        mask &= df[ax].isna() | (df[ax] == nom)
    return mask


def degradation(df: pd.DataFrame, metric: str = "rms_cte") -> pd.DataFrame:
    """Each perturbed job with its nominal twin's metric and the ratio.

    Returns
    -------
    DataFrame
        The perturbed rows with ``nominal`` (twin's metric) and ``ratio`` columns;
        ``ratio`` is ``inf`` when the job did not finish but its twin did, NaN
        when the twin did not finish either.
    """
    axes = perturbation_axes(df)
    if not axes:
        return df.iloc[0:0].assign(nominal=[], ratio=[])
    keys = [c for c in axis_columns(df) if c not in axes and c != "source"]
    nom_mask = nominal_mask(df)
    key_frame = df[keys].astype(str)
    # a nominal job that draws no random numbers exists once (seed 0) for every seed of
    # its randomised variants: look twins up without the seed as well
    unseeded = [i for i, k in enumerate(keys) if k != "seed"]
    twin: dict[tuple, float] = {}
    for idx in df.index[nom_mask]:
        row = df.loc[idx]
        value = row[metric] if row["status"] == "ok" else math.nan
        full = tuple(key_frame.loc[idx])
        twin[full] = value
        twin.setdefault(("*", *(full[i] for i in unseeded)), value)
    out = df[~nom_mask].copy()
    nominal = []
    for i in out.index:
        full = tuple(key_frame.loc[i])
        nominal.append(twin.get(full, twin.get(("*", *(full[j] for j in unseeded)), math.nan)))
    out["nominal"] = nominal
    ratio = []
    for (_, row), n in zip(out.iterrows(), nominal, strict=True):
        if not (isinstance(n, float) and math.isfinite(n)) or n <= 0:
            ratio.append(math.nan)
        elif row["status"] != "ok":
            ratio.append(math.inf)
        else:
            ratio.append(float(row[metric]) / n)
    out["ratio"] = ratio
    return out


def one_axis_curves(
    df: pd.DataFrame, axis: str, metric: str = "rms_cte", deg: pd.DataFrame | None = None
) -> pd.DataFrame:
    """Median ``metric`` ratio to nominal per tracker and value of ``axis``, the other
    perturbation axes at nominal (value at nominal = 1). Rows: axis values; columns:
    trackers; ``inf`` where every run at that value was lost. ``deg``: the result of
    :func:`degradation` for ``metric``, if already computed."""
    others = [a for a in perturbation_axes(df) if a != axis]
    sel = df
    for a in others:
        nom = nominal_value(df, a)
        sel = sel[sel[a].isna() | (sel[a] == nom)]
    deg = degradation(df, metric) if deg is None else deg
    deg = deg[deg.index.isin(sel.index)]
    nom = nominal_value(df, axis)
    rows = {}
    for (val, trk), part in deg.groupby([axis, "tracker"]):
        r = part["ratio"].dropna().to_numpy()
        rows.setdefault(val, {})[trk] = float(np.median(r)) if len(r) else math.nan
    table = pd.DataFrame(rows).T
    if nom is not None and len(table):
        table.loc[nom] = 1.0
    numeric = all(isinstance(v, int | float) for v in table.index)
    if numeric:
        table = table.sort_index()
    else:  # nominal first, then in campaign order
        table = table.loc[sorted(table.index, key=lambda v: v != nom)]
    table.index.name = axis
    return table


def summary(
    df: pd.DataFrame, metric: str = "rms_cte", deg: pd.DataFrame | None = None
) -> pd.DataFrame:
    """Per tracker: perturbed runs, runs lost, median degradation (lost runs count as
    infinitely degraded), worst finished degradation, and the medians of the metric
    at nominal and over the finished perturbed runs; most robust first. ``deg``: the
    result of :func:`degradation` for ``metric``, if already computed."""
    deg = degradation(df, metric) if deg is None else deg
    rows = []
    for trk, part in deg.groupby("tracker"):
        known = part["ratio"].dropna().to_numpy()
        lost = int(np.isinf(known).sum())
        finite = known[np.isfinite(known)]
        rows.append(
            {
                "tracker": trk,
                "perturbed runs": len(known),
                "lost": lost,
                "median ×": float(np.median(known)) if len(known) else math.nan,
                "worst finished ×": float(np.max(finite)) if len(finite) else math.nan,
                f"nominal {metric}": float(np.median(part["nominal"].dropna())),
                f"perturbed {metric}": float(np.median(part.loc[part["status"] == "ok", metric]))
                if (part["status"] == "ok").any()
                else math.nan,
            }
        )
    if not rows:
        return pd.DataFrame()
    tbl = pd.DataFrame(rows).set_index("tracker")
    return tbl.sort_values(["lost", "median ×"])
