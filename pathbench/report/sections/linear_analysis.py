"""The linear analysis of each tracker at the campaign's gains, speeds and plants
(:mod:`pathbench.analysis.linear`), set against what the runs did: the stability the linear model
predicts about a straight, and whether the runs diverged."""

from __future__ import annotations

import hashlib
import json
import math

import pandas as pd

from pathbench.report.context import rows
from pathbench.report.section import section

#: at most this many operating points are analysed (a few ms each)
MAX_POINTS = 400
#: a remaining delay margin [s] under which a point counts as near the boundary
NEAR_S = 0.05


def _label(axes: list[str], row: pd.Series, prefix: str, empty: str) -> str:
    parts = []
    for a in axes:
        v = row.get(a)
        if v is None or (isinstance(v, float) and math.isnan(v)):
            continue
        text = f"{v:g}" if isinstance(v, int | float) and not isinstance(v, bool) else str(v)
        parts.append(f"{a.removeprefix(prefix)} {text}")
    return ", ".join(parts) or empty


def _groups(ctx) -> tuple[dict[bytes, dict], list[str], dict[str, list[str]], int] | None:
    """The operating points of the perfect-state runs at a constant reference speed (a
    speed profile leaves no single operating speed): one per tracker label, gains, nominal
    car, plant, speed, model and control rate, with their runs and how many diverged (the
    first :data:`MAX_POINTS`), and how many points there are."""
    df = ctx.df
    if "tracker" not in df or "course" not in df or not df["course"].notna().any():
        return None
    df = rows(df, df["course"].notna())  # no copy when every row is kept
    if "estimator" in df:
        df = rows(df, df["estimator"].fillna("truth") == "truth")
    # a plant axis: several values, or one beside the nominal plant (NaN: a study's variants)
    axes = [c for c in df.columns if c.startswith("plant.") and df[c].nunique(dropna=False) > 1]
    cols = [c for c in df.columns if c.startswith("tracker.")]
    counts = df.groupby("tracker")[cols].nunique()  # distinct gains per tracker
    gains = {t: [c for c in cols if counts.at[t, c] > 1] for t in counts.index}
    groups: dict[bytes, dict] = {}
    more: set[bytes] = set()  # the points past MAX_POINTS
    keep = ["id", "tracker", "status", *axes, *sorted({c for g in gains.values() for c in g})]
    table = df[keep].reset_index(drop=True)  # only what the labels need
    at = dict(zip(table["id"], range(len(table)), strict=True))
    trackers, diverged = table["tracker"].to_numpy(), (table["status"] == "diverged").to_numpy()
    for jid, sp in ctx.res.specs(list(at)):  # a part at a time: memory stays flat
        i = at[jid]
        if "tracker" not in sp:
            continue
        prof = sp.get("speed_profile") or {}
        if prof and prof.get("name") not in (None, "constant"):
            continue  # the speed varies along the run: no one operating speed to analyse
        sim = sp.get("sim", {})  # what the analysis depends on: not the start or course
        parts = [
            trackers[i],
            sp["tracker"],
            sp["vehicle"],
            sp["plant"],
            sp["speed_kmh"],
            sim.get("model"),
            sim.get("control_hz"),
        ]
        key = hashlib.sha1(json.dumps(parts, sort_keys=True, default=str).encode()).digest()
        g = groups.get(key)
        if g is None and len(groups) < MAX_POINTS:  # a row dict for a point's first run
            g = groups[key] = {"row": table.iloc[i].to_dict(), "spec": sp, "n": 0, "diverged": 0}
        elif g is None:  # too many to analyse: only counted
            more.add(key)
            continue
        g["n"] += 1
        g["diverged"] += bool(diverged[i])
    return groups, axes, gains, len(groups) + len(more)


def _intro(agree: int, known: int, bad: pd.DataFrame) -> str:
    """The section's paragraph: what was compared, how often it agrees, and why not."""
    intro = (
        f"The linear closed loop (dynamic error model, steering lag and delay, the tracker's "
        f"own law linearised through its steer(); rate limit and tyre saturation not "
        f"modelled) about a straight at each tracker's gains, speed and plant, against the "
        f"runs with perfect state: the prediction (unstable ⇔ some run diverged) agrees at "
        f"{agree} of {known} operating points"
    )
    missed = bad[bad["predicted"] == "stable"]
    slow = bad[bad["predicted"] == "UNSTABLE"]
    if len(missed):
        dm = missed["delay margin [s]"].max()
        intro += f". Predicted stable but a run diverged at {len(missed)}: "
        if dm <= NEAR_S:
            intro += (
                f"all near the boundary (remaining delay margin at most {dm:.3f} s), "
                "where the runs' large transients meet the steering rate limit the "
                "linear model leaves out (a test shows such a run converging once the "
                "rate limit is lifted)"
            )
        else:
            intro += (
                f"remaining delay margins up to {dm:.3f} s: those runs leave the linear "
                "model's domain (curved courses, start offsets, tyre saturation, the "
                "steering rate limit)"
            )
    if len(slow):
        intro += (
            f". Predicted unstable but no run diverged at {len(slow)}: spectral radius "
            f"at most {slow['rho'].max():.4f}, an oscillation that grows too slowly to "
            "pass the divergence threshold before the course ends"
        )
    return intro + "."


@section("linear_analysis", order=72)
def linear_analysis(ctx, doc) -> None:
    """Predicted stability (spectral radius, delay margin) per tracker, speed and plant, and
    the runs' divergence beside it."""
    from pathbench.analysis.linear import analyze_point
    from pathbench.model.vehicle.params import VehicleParams

    found = _groups(ctx)
    if found is None:
        return
    groups, axes, gains, total = found
    if not groups or total > MAX_POINTS:
        if groups:
            doc.text(
                f"## Linear analysis\n\n{total} operating points: more than the "
                f"{MAX_POINTS} this section analyses; use `pathbench analyze`.\n"
            )
        return
    rows: list[dict] = []
    for g in groups.values():
        sp, row = g["spec"], g["row"]
        sim = sp.get("sim", {})
        try:
            r = analyze_point(
                sp["tracker"]["name"],
                sp["tracker"]["params"],
                VehicleParams(**sp["vehicle"]),
                sp["speed_kmh"] / 3.6,
                model=sim.get("model", "dynamic"),
                control_period=1.0 / float(sim.get("control_hz", 50.0)),
                plant_vehicle=VehicleParams(**sp["plant"]),
            )
        except Exception as exc:  # a tracker without a linearisation
            r = {
                "rho": math.nan,
                "delay_margin": math.nan,
                "zeta": math.nan,
                "stable": None,
                "why": str(exc),
            }
        pred = r["stable"]
        rows.append(
            {
                "tracker": row["tracker"],
                "speed [km/h]": sp["speed_kmh"],
                "gains": _label(gains.get(row["tracker"], []), row, "tracker.", "-"),
                "plant": _label(axes, row, "plant.", "nominal"),
                "rho": r["rho"],
                "zeta": r["zeta"],
                "delay margin [s]": r["delay_margin"],
                "predicted": "-" if pred is None else ("stable" if pred else "UNSTABLE"),
                "runs diverged": f"{g['diverged']} of {g['n']}",
                "agree": None if pred is None else (pred == (g["diverged"] == 0)),
            }
        )
    tab = pd.DataFrame(rows).sort_values(["tracker", "speed [km/h]", "gains", "plant"])
    if (tab["gains"] == "-").all():
        tab = tab.drop(columns=["gains"])
    known = tab[tab["agree"].notna()]
    agree = int(known["agree"].astype(bool).sum())
    bad = known[~known["agree"].astype(bool)]
    summary = tab.groupby("tracker").apply(
        lambda t: pd.Series(
            {
                "operating points": len(t),
                "predicted unstable": int((t["predicted"] == "UNSTABLE").sum()),
                "with a diverged run": int(t["runs diverged"].map(lambda s: s[0] != "0").sum()),
                "agree": int(t["agree"].fillna(False).astype(bool).sum()),
            }
        ),
        include_groups=False,
    )
    intro = _intro(agree, len(known), bad)
    doc.table("Linear analysis against the runs", summary, intro)
    if len(bad):
        doc.table(
            "Linear analysis: where prediction and runs disagree",
            bad.drop(columns=["agree"]).set_index("tracker"),
        )
    doc.table(
        "Linear analysis: every operating point", tab.drop(columns=["agree"]).set_index("tracker")
    )
