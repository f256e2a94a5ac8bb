"""Speed control: step responses, their metrics, and the change under each plant change."""

from __future__ import annotations

import pandas as pd

from pathbench.plots import speed as plots_speed
from pathbench.report.section import section
from pathbench.sim.metrics import METRICS, names_in

#: plant and road axes, how a change of each reads in a column heading
CHANGES = {
    "plant.mass_delta_kg": lambda v: f"+{v:g} kg",
    "plant.drive_force_scale": lambda v: f"drive force ×{v:g}",
    "plant.rolling_resistance_scale": lambda v: f"rolling resistance ×{v:g}",
    "road.grade_pct": lambda v: f"{v:g} % grade",
}


def _neutral(axis: str) -> float:
    return 1.0 if axis.endswith("_scale") else 0.0


def _conditions(steps: pd.DataFrame) -> list[str]:
    """The plant and road axes that vary in these runs."""
    return [
        c
        for c in steps.columns
        if c.startswith(("plant.", "road.")) and steps[c].nunique(dropna=True) > 1
    ]


def _only(steps: pd.DataFrame, axes: list[str], keep: str | None = None) -> pd.DataFrame:
    """Runs with every axis of ``axes`` but ``keep`` at its neutral value."""
    m = pd.Series(True, index=steps.index)
    for c in axes:
        if c != keep:
            m &= steps[c].fillna(_neutral(c)) == _neutral(c)
    return steps[m]


@section("longitudinal", order=80)
def longitudinal(ctx, doc) -> None:
    """Speed vs time per speed controller, step metrics on the nominal car, and the change of
    each controller's settling and rise times under each plant change."""
    df = ctx.df
    if "rise_time" not in df or not df["rise_time"].notna().any():
        return
    steps = df[df["rise_time"].notna() | df["speed_controller"].notna()].copy()
    steps = (
        steps[steps["scenario"].fillna("tracking") == "tracking"] if "scenario" in steps else steps
    )
    axes = _conditions(steps)
    steps["variant"] = steps["speed_controller"].astype(str)
    if "estimator" in steps and steps["estimator"].nunique() > 1:
        steps["variant"] += ", " + steps["estimator"].astype(str)
    mass = "plant.mass_delta_kg" if "plant.mass_delta_kg" in axes else None
    shown = _only(steps, axes, mass).copy()
    if mass:
        shown["variant"] += shown[mass].map(lambda m: f", +{m:g} kg")
    nominal = _only(steps, axes)
    cols = [n for n in names_in("longitudinal") if n in nominal]
    tbl = nominal.groupby("variant", sort=False)[cols].mean()
    tbl.columns = [f"{n} [{METRICS.get(n).unit}]" for n in cols]
    tbl.index.name = "speed controller"
    doc.table("Speed control: step response", tbl, "On the nominal car." if axes else "")
    traces = ctx.traces(shown, lambda row: row["variant"])
    if traces:
        ctl = list(dict.fromkeys(shown["speed_controller"].astype(str)))
        style = {
            r["variant"]: (
                ctl.index(str(r["speed_controller"])),
                "--" if mass and r[mass] != 0 else "-",
            )
            for _, r in shown.iterrows()
        }
        settle = shown["settling_time"].max()
        t_max = float(settle) * 1.5 + 2.0 if pd.notna(settle) else None
        doc.figure(
            "speed_response",
            plots_speed.speed_response(
                traces, title="speed step response", style=style, t_max=t_max
            ),
            "speed against time with the reference, per speed controller"
            + (" on the nominal car (solid) and with the added mass (dashed)" if mass else ""),
        )
    _gains(ctx, doc, shown, traces)
    if axes:
        _changes(ctx, doc, steps, axes)


def _changes(ctx, doc, steps: pd.DataFrame, axes: list[str]) -> None:
    """Settling and rise time per speed controller on the nominal car and under each single
    plant change (the other axes neutral), with the change from nominal."""
    nominal = _only(steps, axes).groupby("variant", sort=False)[["settling_time", "rise_time"]]
    base = nominal.mean()
    for metric, title in (("settling_time", "settling time [s]"), ("rise_time", "rise time [s]")):
        table = pd.DataFrame({"nominal": base[metric].map(lambda v: f"{v:.2f}")})
        deltas: dict[str, pd.Series] = {}
        for axis in axes:
            for val in sorted(v for v in steps[axis].dropna().unique() if v != _neutral(axis)):
                part = _only(steps, axes, axis)
                part = part[part[axis] == val].groupby("variant", sort=False)[metric].mean()
                name = CHANGES.get(axis, lambda v, a=axis: f"{a} = {v:g}")(val)
                d = part - base[metric]
                deltas[name] = d
                table[name] = [
                    f"{part.get(i, float('nan')):.2f} ({d.get(i, float('nan')):+.2f})"
                    for i in table.index
                ]
        table.index.name = "speed controller"
        doc.table(
            f"Speed control: {title} under each plant change",
            table,
            "Each plant change alone (the others at their nominal values); in brackets "
            "the change from the nominal car.",
        )
        if metric == "settling_time":
            for name, d in deltas.items():
                d = d.dropna()
                if len(d):
                    ctx.findings.append(
                        f"- {name} changes the settling time least with **{d.abs().idxmin()}** ("
                        + ", ".join(f"{c}: {v:+.2f} s" for c, v in d.items())
                        + ")"
                    )


def _gains(ctx, doc, steps: pd.DataFrame, traces: dict) -> None:
    """The adaptive controllers' gains against time, with their bounds and the time spent
    at a bound (the bound, not the adaptation, may be what makes them fast)."""
    adaptive = {lbl: tr for lbl, tr in traces.items() if "speed_kp" in tr.columns}
    if not adaptive:
        return
    bounds: dict[str, tuple[float, float] | None] = {}
    rows = []
    for _, row in steps.iterrows():
        lbl = row["variant"]
        if lbl not in adaptive:
            continue
        g = row.get("speed.gain_max")
        bounded = g is not None and not pd.isna(g)
        bounds[lbl] = (g * row["speed.kp"], g * row["speed.ki"]) if bounded else None
        rows.append(
            {
                "speed controller": lbl,
                "gain bound [× initial]": f"{g:g}" if bounded else "none",
                "time at a bound [s]": row.get("time_at_bound"),
                "final Kp": row.get("kp_final"),
                "final Ki": row.get("ki_final"),
            }
        )
    if rows:
        doc.table(
            "Adaptive gains: bounds and time at a bound",
            pd.DataFrame(rows).set_index("speed controller"),
        )
    doc.figure(
        "adaptive_gains",
        plots_speed.gain_trajectories(adaptive, bounds, title="adaptive speed-controller gains"),
        "Kp and Ki of each adaptive speed controller against time (log scale), its upper "
        "bounds dashed",
    )
