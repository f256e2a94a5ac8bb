"""Gain tuning: sweep a tracker's gains over a campaign's courses and speeds, pick the best.

``tune`` builds a grid campaign from a base campaign (its courses, speeds, vehicle,
simulation and noise settings; the tracker's other parameters as the campaign sets
them), runs it through the same engine as ``pathbench run`` (same job ids, so
finished jobs are reused, resumable, parallel, Dask-capable), and selects. A *cell*
is one run condition — every axis that varies in the grid except the tuned gains
(course, speed, plant, seed, …); each run's objective is normalised by the best
objective of its cell (``J / J_best ≥ 1``, so every cell weighs the same whatever its
scale); diverged, failed and timed-out runs count as infinitely bad but stay in the table:

* the best grid point per ``by`` group (by default per course and speed, i.e. per
  cell): the smallest worst normalised objective over the group's cells — for a
  one-cell group, the lowest objective;
* one **robust** choice over all cells: the grid point with the smallest *worst*
  normalised objective (a point that fails to finish in any cell has worst = ∞). If
  every point fails somewhere, there is no robust choice and the result says so;
* the robust choice's margin: the nearest grid point (in grid steps) that did not
  finish somewhere, and where.

``refine`` then runs a bounded scalar optimisation (``scipy.optimize.minimize_scalar``,
method ``bounded``) of the worst normalised objective over one gain, between the
grid neighbours of the robust choice.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path as FsPath
from typing import Any

import numpy as np
import pandas as pd

from pathbench.campaign.schema import Campaign
from pathbench.core.errors import ConfigError
from pathbench.core.registry import suggest
from pathbench.core.sweeps import parse_sweep

__all__ = ["Selection", "parse_sweep", "select", "tune", "tune_campaign"]


def tune_campaign(base: Campaign, tracker: str, sweeps: dict[str, list[float]]) -> Campaign:
    """The grid campaign: ``base`` with only ``tracker``, its ``sweeps`` applied (built from
    ``base``'s located mapping, so a mistake is reported at the user's line)."""
    from pathbench.campaign.files import located
    from pathbench.campaign.schema import build_campaign
    from pathbench.control.trackers import TRACKERS

    if base.raw is None:
        raise ValueError("tune_campaign needs a campaign loaded from a file or text")
    raw = located(base.raw, dict(base.raw))
    trackers = raw.get("trackers") or located(raw, {})
    base_trk = trackers.get(tracker) if isinstance(trackers, dict) else None
    base_trk = base_trk if isinstance(base_trk, dict) else located(trackers, {})
    # a named variant (``mpc_dynamic: {tracker: mpc, …}``) keeps its label and its tracker
    cls = TRACKERS.get(base_trk.get("tracker", tracker))
    # the campaign's fixed values are kept, its sweeps replaced
    fixed = {k: v for k, v in base_trk.items() if not isinstance(v, list | dict)}
    params = located(base_trk, fixed)
    names = [f for f in cls.Params.__dataclass_fields__]
    for gain, values in sweeps.items():
        if gain not in names:
            raise ConfigError(
                f"{tracker} has no gain '{gain}'", key="--sweep", hint=suggest(gain, names)
            )
        params[gain] = list(values)
    raw["trackers"] = located(trackers, {tracker: params})
    raw["name"] = f"{base.name}-tune-{tracker}"
    return build_campaign(raw, base.source or "<tune>")


@dataclass
class Selection:
    """Best gains, per group and robust.

    Attributes
    ----------
    table
        Every run with its ``objective`` (∞ if it did not finish) and ``normalised``
        objective (divided by the best of its cell).
    best
        Per ``by`` group: the grid point with the smallest worst normalised objective
        over the group's cells, its mean ``objective`` over them, ``worst_normalised``
        and the number of ``cells``.
    robust
        The grid point with the smallest worst normalised objective over all cells.
    nearest_failure
        The grid point nearest to ``robust`` (in grid steps of each gain) that did not
        finish somewhere: ``gains``, ``steps`` and ``failed_in`` (the cells); None if
        every point finished everywhere.
    """

    table: pd.DataFrame
    best: pd.DataFrame
    robust: dict[str, float] | None
    robust_worst: float
    gains: list[str]
    message: str = ""
    refined: dict[str, Any] = field(default_factory=dict)
    cells: list[str] = field(default_factory=list)
    nearest_failure: dict[str, Any] | None = None
    files: list[FsPath] = field(default_factory=list)

    def snippet(self, tracker: str, fixed: dict[str, Any] | None = None) -> str:
        """YAML to paste into a campaign (the robust choice; ``fixed``: a named variant's
        own entries, e.g. ``{tracker: mpc, model: dynamic}``)."""
        if self.robust is None:
            return f"# no robust choice for {tracker}: {self.message}"
        vals = {**(fixed or {}), **self.robust, **self.refined.get("gains", {})}
        inner = ", ".join(
            f"{k}: {v:.6g}" if isinstance(v, float) else f"{k}: {v}" for k, v in vals.items()
        )
        return f"trackers:\n  {tracker}: {{{inner}}}"

    def margin_text(self) -> str:
        """The robust choice's distance to the nearest grid point that failed, in words."""
        nf = self.nearest_failure
        if self.robust is None:
            return ""
        if nf is None:
            return "every grid point finished in every cell"
        pt = ", ".join(f"{g}={v:g}" for g, v in nf["gains"].items())
        where = "; ".join(nf["failed_in"][:3]) + (" …" if len(nf["failed_in"]) > 3 else "")
        steps = nf["steps"]
        return (
            f"nearest grid point that did not finish: {pt}, {steps} grid step"
            f"{'s' if steps != 1 else ''} away (at {where})"
        )


def _cell_label(cells: list[str], key: Any) -> str:
    key = key if isinstance(key, tuple) else (key,)
    parts = []
    for c, v in zip(cells, key, strict=True):
        if c == "speed_kmh":
            parts.append(f"{v:g} km/h")
        else:
            parts.append(f"{c}={v:g}" if isinstance(v, float) else f"{c}={v}")
    return ", ".join(parts)


def select(
    df: pd.DataFrame,
    gains: list[str],
    objective: str,
    by: list[str],
    cells: list[str] | None = None,
) -> Selection:
    """Best per group and the robust minimax choice (see the module docstring).

    Parameters
    ----------
    df
        One row per run with ``status``, the ``objective`` column, the ``cells`` columns
        and one column ``tracker.<gain>`` per gain.
    by
        Columns of the groups that get a best point each (e.g. ``["course"]``).
    cells
        Columns that tell one run condition from another (course, speed, …): each run
        is normalised by the best objective of its cell, so every cell weighs the same
        whatever its scale. Default ``by``; ``by`` columns are always cells.
    """
    gcols = [f"tracker.{g}" for g in gains]
    cells = list(dict.fromkeys([*by, *(cells or [])]))
    t = df.copy()
    t["objective"] = np.where(t["status"] == "ok", t[objective].astype(float), np.inf)
    t.loc[~np.isfinite(t["objective"]), "objective"] = np.inf
    cell_best = t.groupby(cells)["objective"].transform("min")
    t["normalised"] = np.where(
        np.isfinite(cell_best) & (cell_best > 0), t["objective"] / cell_best, np.inf
    )
    t.loc[(t["objective"] == cell_best) & np.isfinite(cell_best), "normalised"] = 1.0
    # per by-group and grid point: worst normalised over the group's cells, mean objective
    per = t.groupby([*by, *gcols]).agg(
        worst_normalised=("normalised", "max"),
        objective=("objective", "mean"),
        cells=("normalised", "size"),
    )
    per = per.reset_index()
    fin = per[np.isfinite(per["worst_normalised"])]
    if len(fin):
        order = fin.sort_values([*by, "worst_normalised", "objective"])
        best = order.groupby(by, sort=False).head(1).reset_index(drop=True)
    else:
        best = fin
    worst = t.groupby(gcols)["normalised"].max()
    nearest = None
    if len(worst) and np.isfinite(worst.min()):
        key = worst.idxmin()
        key = key if isinstance(key, tuple) else (key,)
        robust = {g: float(v) for g, v in zip(gains, key, strict=True)}
        msg = ""
        rw = float(worst.min())
        nearest = _nearest_failure(t, worst, gains, key, cells)
    else:
        robust, rw = None, math.inf
        msg = (
            "every grid point diverged or failed in at least one "
            f"{'/'.join(cells)} cell, so no gain works everywhere"
        )
    if not np.isfinite(t["objective"]).any():
        msg = "every run diverged or failed: no gain finishes any course"
    return Selection(t, best, robust, rw, gains, msg, cells=cells, nearest_failure=nearest)


def _nearest_failure(
    t: pd.DataFrame, worst: pd.Series, gains: list[str], key: tuple, cells: list[str]
) -> dict[str, Any] | None:
    """The failing grid point nearest to ``key`` (Chebyshev distance in grid steps)."""
    failing = [k if isinstance(k, tuple) else (k,) for k in worst.index[~np.isfinite(worst)]]
    if not failing:
        return None
    grids = [sorted(set(t[f"tracker.{g}"].astype(float))) for g in gains]

    def steps(k: tuple) -> int:
        return max(
            abs(grid.index(float(a)) - grid.index(float(b)))
            for grid, a, b in zip(grids, k, key, strict=True)
        )

    near = min(
        failing,
        key=lambda k: (
            steps(k),
            sum(abs(float(a) - float(b)) for a, b in zip(k, key, strict=True)),
        ),
    )
    mask = np.ones(len(t), dtype=bool)
    for g, v in zip(gains, near, strict=True):
        mask &= np.isclose(t[f"tracker.{g}"].astype(float), float(v))
    bad = t[mask & ~np.isfinite(t["objective"])]
    failed_in = [
        f"{_cell_label(cells, tuple(r[c] for c in cells))}: {r['status']}"
        for _, r in bad.iterrows()
    ]
    return {
        "gains": {g: float(v) for g, v in zip(gains, near, strict=True)},
        "steps": steps(near),
        "failed_in": failed_in,
    }


def tune(
    base: Campaign,
    tracker: str,
    sweeps: dict[str, list[float]],
    *,
    objective: str = "rms_cte",
    by: list[str] | None = None,
    out: str | FsPath | None = None,
    refine: bool = False,
    reuse_from: str | FsPath | None = None,
    **run_kwargs: Any,
) -> tuple[Selection, FsPath]:
    """Run the grid and select (see the module docstring); writes ``tune.parquet``
    and the sensitivity figures into ``out`` (default ``results/<name>-tune-<tracker>``).

    Finished jobs of the grid found in ``reuse_from`` (default: the base campaign's
    folder ``results/<name>``) are copied in first and not run again (same job ids).
    """
    from pathbench.execution.runner import run_campaign
    from pathbench.plots import runs as plots
    from pathbench.plots import tuning as plots_tuning
    from pathbench.results.files import table, write_parquet
    from pathbench.sim.metrics import METRICS

    if objective not in METRICS:
        raise ConfigError(
            f"unknown objective '{objective}'",
            key="--objective",
            hint=suggest(objective, METRICS.names()),
        )
    if not sweeps:
        raise ConfigError("give at least one --sweep GAIN=SPEC", key="--sweep")
    by = by or ["course", "speed_kmh"]
    camp = tune_campaign(base, tracker, sweeps)
    for b in by:
        if b not in camp.axes:
            raise ConfigError(
                f"no axis '{b}' to group by", key="--by", hint=suggest(b, list(camp.axes))
            )
    dest = FsPath(out) if out else FsPath("results") / camp.name
    _reuse(camp, FsPath(reuse_from) if reuse_from else FsPath("results") / base.name, dest)
    run_campaign(camp, dest, **run_kwargs)
    df = pd.read_parquet(dest / "metrics.parquet")
    gains = list(sweeps)
    gcols = {f"tracker.{g}" for g in gains}
    # every axis that varies (course, speed, plant, seed, …) tells one cell from another
    cells = [a for a, v in camp.axes.items() if len(v) > 1 and a not in gcols and a != "tracker"]
    sel = select(df, gains, objective, by, cells)
    cols = [
        "id",
        *sel.cells,
        *[f"tracker.{g}" for g in gains],
        "status",
        objective,
        "objective",
        "normalised",
    ]
    out_tbl = sel.table[[c for c in dict.fromkeys(cols) if c in sel.table]].copy()
    arrays = {c: out_tbl[c].to_numpy() for c in out_tbl.columns}
    unit = METRICS.get(objective).unit
    write_parquet(
        dest / "tune.parquet",
        table(
            arrays,
            {objective: unit, "objective": unit, "normalised": "-", "speed_kmh": "km/h"},
            {
                "objective": f"{objective}, infinite if the run did not finish",
                "normalised": "objective / best objective of its group",
            },
        ),
    )
    plots.save(
        plots_tuning.sensitivity(sel.table, gains, sel.cells, objective), dest / "sensitivity.png"
    )
    sel.files = [dest / "tune.parquet", dest / "sensitivity.png"]
    if len(gains) == 2:
        plots.save(plots_tuning.tune_heatmap(sel.table, gains), dest / "heatmap.png")
        sel.files.append(dest / "heatmap.png")
    if refine and sel.robust is not None:
        quiet = {**run_kwargs, "progress": None}  # one evaluation = one small run: no bars
        sel.refined = _refine(base, tracker, sweeps, sel, objective, sel.cells, dest, quiet)
    return sel, dest


def _reuse(camp: Campaign, source: FsPath, dest: FsPath) -> int:
    """Copy finished records (and traces) of ``camp``'s jobs from ``source`` to ``dest``."""
    from pathbench.results.store import ResultsDir

    return ResultsDir(dest).adopt(ResultsDir(source), [j.job_id for j in camp.jobs])


def _refine(
    base: Campaign,
    tracker: str,
    sweeps: dict[str, list[float]],
    sel: Selection,
    objective: str,
    by: list[str],
    dest: FsPath,
    run_kwargs: dict[str, Any],
) -> dict[str, Any]:
    """Bounded scalar optimisation of the worst normalised objective over the first gain."""
    from scipy.optimize import minimize_scalar

    from pathbench.execution.runner import run_campaign

    assert sel.robust is not None
    gain = sel.gains[0]
    grid = sorted(sweeps[gain])
    x0 = sel.robust[gain]
    i = grid.index(x0)
    lo, hi = grid[max(i - 1, 0)], grid[min(i + 1, len(grid) - 1)]
    if lo == hi:
        return {"note": "a single grid value: nothing to refine"}
    fixed = {g: [v] for g, v in sel.robust.items() if g != gain}
    # by: the cells (each evaluation is normalised by the grid's best of its cell)
    group_best = sel.table[np.isfinite(sel.table["objective"])].groupby(by)["objective"].min()
    evals: list[tuple[float, float]] = []

    def worst(x: float) -> float:
        camp = tune_campaign(base, tracker, {**fixed, gain: [float(x)]})
        run_campaign(camp, dest / "refine", force=True, **run_kwargs)
        df = pd.read_parquet(dest / "refine" / "metrics.parquet")
        df = df[np.isclose(df[f"tracker.{gain}"], x)]
        if (df["status"] != "ok").any():
            val = math.inf
        else:
            j = df.set_index(by)[objective]
            val = float((j / group_best.reindex(j.index)).max())
        evals.append((float(x), val))
        return val if math.isfinite(val) else 1e9

    r = minimize_scalar(
        worst, bounds=(lo, hi), method="bounded", options={"maxiter": 8, "xatol": 1e-3 * (hi - lo)}
    )
    best_x, best_v = min(evals, key=lambda e: e[1])
    return {
        "gains": {gain: best_x} if best_v < sel.robust_worst else {},
        "worst_normalised": best_v,
        "grid_worst_normalised": sel.robust_worst,
        "gain_pct": 100.0 * (sel.robust_worst - best_v) / sel.robust_worst,
        "evaluations": len(evals),
        "converged": bool(r.success),
    }
