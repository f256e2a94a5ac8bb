"""Stability maps: the linear analysis (:mod:`pathbench.analysis.linear`) of one tracker over a grid
of speeds × one swept parameter (a tracker gain, or ``extra_steer_delay``), its cross-check
against the nonlinear simulator, and ``analyze.parquet``.

The cross-check (:func:`check`) runs the full simulator — dynamic bicycle with Fiala tyres,
the actuator with its rate limit, a 0.1 m initial offset on a 2 km straight, 40 s — at grid
points, and calls a run *converged* when it did not diverge and its largest |cte| over the
last 5 s is below the initial offset. Points within one grid step of the predicted boundary
are marked (``near_boundary``): there a linear prediction cannot be expected to decide.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path as FsPath
from typing import Any

import numpy as np
import pandas as pd

from pathbench.analysis.linear import analyze_point
from pathbench.core.errors import ConfigError
from pathbench.model.vehicle.params import VehicleParams

#: the column of the delay sweep
DELAY = "extra_steer_delay"
#: units and meanings of analyze.parquet's columns
COLUMNS = {
    "speed_kmh": ("km/h", "forward speed"),
    "rho": ("-", "spectral radius of the discrete closed loop (< 1: stable)"),
    "stable": ("-", "rho < 1"),
    "zeta": ("-", "damping ratio of the dominant pole (continuous equivalent)"),
    "wn": ("rad/s", "natural frequency of the dominant pole"),
    "gain_margin": ("-", "gain increase factor the loop tolerates"),
    "gain_margin_low": ("-", "gain decrease factor a conditionally stable loop tolerates"),
    "phase_margin_deg": ("deg", "phase margin at the steering command"),
    "delay_margin": ("s", "extra transport delay the loop tolerates"),
    "crossover": ("rad/s", "gain-crossover frequency"),
    "ss_cte": ("m", "linear steady-state cross-track error on the arc"),
    "fit_residual": ("-", "relative residual of the tracker's identified linear law"),
    DELAY: ("s", "steering delay added to the vehicle's"),
    "sim_converged": ("-", "the nonlinear simulation converged (cross-check)"),
    "sim_max_late_cte": ("m", "largest |cte| over the last 5 s of the simulation"),
    "near_boundary": ("-", "within one grid step of the predicted stability boundary"),
}


@dataclass
class Analysis:
    """A stability map.

    Attributes
    ----------
    tracker : str
        Registered tracker name; ``params`` its fixed parameters.
    vehicle : VehicleParams
    sweep : str or None
        The swept parameter (a tracker gain or ``extra_steer_delay``), or None.
    kappa : float
        Path curvature [1/m]; ``model`` the plant model; ``control_period`` [s].
    table : pandas.DataFrame
        One row per grid point (columns of :data:`COLUMNS` that apply).
    """

    tracker: str
    params: dict[str, Any]
    vehicle: VehicleParams
    sweep: str | None
    kappa: float
    model: str
    control_period: float
    table: pd.DataFrame
    files: list[FsPath] = field(default_factory=list)

    def to_pandas(self) -> pd.DataFrame:
        """The grid as a table."""
        return self.table.copy()

    def boundary(self) -> pd.DataFrame:
        """Per speed, the smallest and the largest swept value that are stable (NaN if none)."""
        if self.sweep is None:
            return self.table[["speed_kmh", "stable"]]
        rows = []
        for v, g in self.table.groupby("speed_kmh"):
            st = g[g["stable"]][self.sweep]
            rows.append(
                {
                    "speed_kmh": v,
                    "stable_from": st.min() if len(st) else math.nan,
                    "stable_to": st.max() if len(st) else math.nan,
                }
            )
        return pd.DataFrame(rows)

    def plot(self, color: str = "rho") -> Any:
        """The stability map figure (:func:`pathbench.plots.analysis.stability_map`)."""
        from pathbench.plots.analysis import stability_map

        return stability_map(
            self.table, self.sweep, color=color, title=f"{self.tracker} on {self.vehicle.name}"
        )

    def write(self, out: str | FsPath, color: str = "rho") -> list[FsPath]:
        """``analyze.parquet`` and ``stability_map.png`` into ``out``."""
        from pathbench.plots.runs import save
        from pathbench.results.files import table, write_parquet

        dest = FsPath(out)
        dest.mkdir(parents=True, exist_ok=True)
        df = self.table
        cols = {c: df[c].to_numpy() for c in df.columns}
        units = {c: COLUMNS.get(c, ("-", ""))[0] for c in cols}
        desc = {c: COLUMNS.get(c, ("", f"tracker parameter {c}"))[1] for c in cols}
        meta = {
            "tracker": self.tracker,
            "vehicle": self.vehicle.name,
            "model": self.model,
            "kappa": f"{self.kappa:g}",
            "control_period": f"{self.control_period:g}",
            "params": repr(self.params),
        }
        write_parquet(dest / "analyze.parquet", table(cols, units, desc, metadata=meta))
        save(self.plot(color), dest / "stability_map.png")
        self.files = [dest / "analyze.parquet", dest / "stability_map.png"]
        return self.files


def _checked_sweep(tracker: str, sweep: str | None) -> None:
    from pathbench.control.trackers import TRACKERS
    from pathbench.core.registry import suggest

    if sweep is None or sweep == DELAY:
        return
    names = list(TRACKERS.get(tracker).Params.__dataclass_fields__)
    if sweep not in names:
        raise ConfigError(
            f"{tracker} has no parameter '{sweep}'",
            key="--sweep",
            hint=suggest(sweep, [*names, DELAY]),
        )


def analyze(
    tracker: str,
    *,
    params: dict[str, Any] | None = None,
    vehicle: VehicleParams,
    speeds_kmh: list[float],
    sweep: tuple[str, list[float]] | None = None,
    kappa: float = 0.0,
    model: str = "dynamic",
    control_period: float = 0.02,
) -> Analysis:
    """The linear analysis of ``tracker`` at every speed × swept value."""
    name, values = sweep if sweep is not None else (None, [None])
    _checked_sweep(tracker, name)
    if not speeds_kmh or min(speeds_kmh) <= 0:
        raise ConfigError(f"speeds must be > 0 km/h, got {speeds_kmh}", key="--speed-kmh")
    rows = []
    for v in speeds_kmh:
        for val in values:
            p = dict(params or {})
            extra = 0.0
            if name == DELAY:
                extra = float(val)
            elif name is not None:
                p[name] = val
            r = analyze_point(
                tracker,
                p,
                vehicle,
                v / 3.6,
                kappa=kappa,
                model=model,
                control_period=control_period,
                extra_delay=extra,
            )
            row = {"speed_kmh": float(v)}
            if name is not None:
                row[name] = float(val)
            row.update({k: r[k] for k in COLUMNS if k in r})
            rows.append(row)
    df = pd.DataFrame(rows)
    return Analysis(tracker, dict(params or {}), vehicle, name, kappa, model, control_period, df)


def _near(an: Analysis) -> np.ndarray:
    """Grid points within one grid step (along either axis) of a change of stability."""
    df = an.table
    speeds = sorted(df["speed_kmh"].unique())
    vals = sorted(df[an.sweep].unique()) if an.sweep else [None]
    grid = {}
    for _, r in df.iterrows():
        grid[(r["speed_kmh"], r[an.sweep] if an.sweep else None)] = bool(r["stable"])
    out = []
    for _, r in df.iterrows():
        i = speeds.index(r["speed_kmh"])
        j = vals.index(r[an.sweep]) if an.sweep else 0
        me = grid[(speeds[i], vals[j])]
        nb = [
            (speeds[a], vals[b])
            for a, b in ((i - 1, j), (i + 1, j), (i, j - 1), (i, j + 1))
            if 0 <= a < len(speeds) and 0 <= b < len(vals)
        ]
        out.append(any(grid[k] != me for k in nb))
    return np.array(out)


def simulate_converges(
    tracker: str,
    params: dict[str, Any],
    vehicle: VehicleParams,
    speed_kmh: float,
    extra_delay: float = 0.0,
    offset: float = 0.1,
) -> tuple[bool, float]:
    """Whether the nonlinear closed loop from ``offset`` [m] on a straight converges, and
    its largest |cte| [m] over the last 5 s (∞ if it diverged)."""
    from pathbench.model.courses import build_course
    from pathbench.sim.loop import simulate
    from pathbench.sim.runspec import RunSpec

    plant = dataclasses.replace(vehicle, steer_delay=vehicle.steer_delay + extra_delay)
    spec = RunSpec.create(
        course=build_course("straight", {"length": 2000.0}),
        speed_kmh=speed_kmh,
        tracker=tracker,
        tracker_params=params,
        vehicle=vehicle,
        plant=plant,
        sim={"initial_offset": offset, "duration_s": 40.0},
    )
    res = simulate(spec)
    if res.status == "diverged":
        return False, math.inf
    t = np.asarray(res.trace["t"])
    late = float(np.max(np.abs(np.asarray(res.trace["cte"])[t > t[-1] - 5.0])))
    return late < offset, late


def check(an: Analysis, every: int = 1) -> Analysis:
    """Add the nonlinear simulator's verdict at every ``every``-th grid point (and at every
    point next to the predicted boundary); columns ``sim_converged``, ``sim_max_late_cte``,
    ``near_boundary``. Only straight-line maps are checked (the simulation starts off a
    straight)."""
    if an.kappa != 0.0:
        raise ConfigError(
            "the simulator check runs on a straight: use --curvature 0", key="--check"
        )
    df = an.table
    near = _near(an)
    conv = np.full(len(df), np.nan)
    late = np.full(len(df), np.nan)
    for i, (_, r) in enumerate(df.iterrows()):
        if not (near[i] or i % every == 0):
            continue
        p = dict(an.params)
        extra = 0.0
        if an.sweep == DELAY:
            extra = float(r[DELAY])
        elif an.sweep:
            p[an.sweep] = float(r[an.sweep])
        ok, mx = simulate_converges(an.tracker, p, an.vehicle, float(r["speed_kmh"]), extra)
        conv[i], late[i] = float(ok), mx
    df = df.assign(sim_converged=conv, sim_max_late_cte=late, near_boundary=near)
    return dataclasses.replace(an, table=df)


def agreement(an: Analysis) -> tuple[int, int]:
    """(checked points away from the boundary whose simulation agrees with the prediction,
    checked points away from the boundary)."""
    df = an.table
    if "sim_converged" not in df:
        return 0, 0
    m = df["sim_converged"].notna() & ~df["near_boundary"].astype(bool)
    agree = (df.loc[m, "sim_converged"].astype(bool) == df.loc[m, "stable"].astype(bool)).sum()
    return int(agree), int(m.sum())
