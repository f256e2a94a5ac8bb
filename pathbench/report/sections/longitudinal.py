"""Speed control: step responses, their metrics, and the effect of a mass change."""

from __future__ import annotations

import pandas as pd

from pathbench.metrics import METRICS, names_in
from pathbench.report import plots
from pathbench.report.section import section


@section("longitudinal", order=80)
def longitudinal(ctx, doc) -> None:
    """Speed vs time per speed controller and plant variant, step metrics, mass change."""
    df = ctx.df
    if "rise_time" not in df or not df["rise_time"].notna().any():
        return
    steps = df[df["rise_time"].notna()].copy()
    mass = "plant.mass_delta_kg" if "plant.mass_delta_kg" in steps else None
    steps["variant"] = steps["speed_controller"].astype(str)
    if mass:
        steps["variant"] += steps[mass].map(lambda m: f", +{m:g} kg")
    traces = ctx.traces(steps, lambda row: row["variant"])
    if traces:
        doc.figure(
            "speed_response",
            plots.speed_response(traces, title="speed step response"),
            "speed against time with the reference, per speed controller and plant",
        )
    _gains(ctx, doc, steps, traces)
    cols = [n for n in names_in("longitudinal") if n in steps]
    tbl = steps.groupby("variant")[cols].mean()
    tbl.columns = [f"{n} [{METRICS.get(n).unit}]" for n in cols]
    tbl.index.name = "speed controller"
    doc.table("Speed control: step response", tbl)
    if not mass or steps[mass].nunique() < 2:
        return
    lo, hi = steps[mass].min(), steps[mass].max()
    rows = []
    for ctl, part in steps.groupby("speed_controller"):
        a = part[part[mass] == lo][["rise_time", "settling_time"]].mean()
        b = part[part[mass] == hi][["rise_time", "settling_time"]].mean()
        rows.append(
            {
                "speed controller": ctl,
                "rise time change [s]": b["rise_time"] - a["rise_time"],
                "settling time change [s]": b["settling_time"] - a["settling_time"],
            }
        )
    ch = pd.DataFrame(rows).set_index("speed controller")
    doc.table(f"Speed control: effect of +{hi - lo:g} kg", ch)
    best = ch["settling time change [s]"].abs().idxmin()
    ctx.findings.append(
        f"- adding {hi - lo:g} kg changes the settling time least with **{best}** ("
        + ", ".join(f"{c}: {v:+.2f} s" for c, v in ch["settling time change [s]"].items())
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
        rows.append({"speed controller": lbl,
                     "gain bound [× initial]": f"{g:g}" if bounded else "none",
                     "time at a bound [s]": row.get("time_at_bound"),
                     "final Kp": row.get("kp_final"), "final Ki": row.get("ki_final")})  # fmt: skip
    doc.figure(
        "adaptive_gains",
        plots.gain_trajectories(adaptive, bounds, title="adaptive speed-controller gains"),
        "Kp and Ki of each adaptive speed controller against time (log scale), its upper "
        "bounds dashed",
    )
    if rows:
        doc.table("Adaptive gains: bounds and time at a bound",
                  pd.DataFrame(rows).set_index("speed controller"))  # fmt: skip
