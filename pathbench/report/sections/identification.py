"""Plant identification (``pathbench identify --input square,sine``): each record's fitted
structures with their 95 % intervals and information criteria, the structure chosen, what
the record cannot identify, and the gains designed from it."""

from __future__ import annotations

import json
import math

import pandas as pd

from pathbench.longitudinal.identify import SYMBOL, plain
from pathbench.report.section import section


def _records(root) -> dict[str, dict]:
    out = {}
    for f in sorted(root.glob("*/ident.json")):
        try:
            out[f.parent.name] = json.loads(f.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            continue
    return out


#: parameter order in the tables
ORDER = ("k", "K", "tau", "tau1", "tau2", "theta", "b", "c")


def _ordered(params: dict) -> list:
    return sorted(params.items(), key=lambda kv: ORDER.index(kv[0]) if kv[0] in ORDER else 99)


def _param(p: dict) -> str:
    lo, hi = p["ci95"]
    half = (hi - lo) / 2 if math.isfinite(lo) and math.isfinite(hi) else math.nan
    return f"{plain(p['value'])} ± {plain(half, 2)}"


@section("identification", order=79)
def identification(ctx, doc) -> None:
    """Fits with intervals and the chosen structure, warnings, and the designs."""
    recs = _records(ctx.res.root)
    if not recs:
        return
    rows = []
    for name, r in recs.items():
        for struct, f in r["fits"].items():
            k, ks = f["slope"]
            rows.append(
                {
                    "record": name,
                    "structure": struct,
                    "parameters (± 95 % half-width)": ", ".join(
                        f"{SYMBOL[p]}={_param(v)}"
                        + (" (not identifiable)" if p in f["unidentifiable"] else "")
                        for p, v in _ordered(f["params"])
                    ),
                    "K/τ [m/s² per unit]": f"{k:.4g} ± {1.96 * ks:.2g}",
                    "R²": f"{f['r2']:.4f}",
                    "AIC": f"{f['aic']:.1f}",
                    "BIC": f"{f['bic']:.1f}",
                    "chosen": "yes" if struct == r["chosen"] else "",
                }
            )
    doc.table(
        "Identification: fitted models",
        pd.DataFrame(rows).set_index("record"),
        "Every structure fitted to each record by least squares; intervals from the fit's "
        "Jacobian (inflated for residual autocorrelation); the lowest BIC is chosen.",
    )
    truth = next((r["truth"] for r in recs.values() if r.get("truth")), None)
    if truth:
        doc.text(
            f"Physical linearisation of the simulated car at the records' mean speed: "
            f"τ = {truth['tau']:.4g} s, K = {truth['K']:.4g} m/s, K/τ = "
            f"{truth['slope']:.4g} m/s² per unit throttle, second lag (powertrain) "
            f"{truth['tau2']:g} s.\n"
        )
    design = []
    for name, r in recs.items():
        d, c = r["design"], r.get("check") or {}
        design.append(
            {
                "record": name,
                "chosen": r["chosen"],
                "kp": f"{d['kp']:.4g}",
                "ki": f"{d['ki']:.4g}",
                "rise target [s]": f"{d['target']['rise_time']:g}",
                "reachable": "yes"
                if d["reachable"]
                else f"no (full throttle: {d['min_rise_time']:.2f} s)",
                "rise on the simulator [s]": f"{c.get('rise_time', math.nan):.2f}",
                "warnings": "; ".join(r.get("warnings", [])) or "-",
            }
        )
    doc.table(
        "Identification: designs",
        pd.DataFrame(design).set_index("record"),
        "PI gains designed on each record's chosen model; the comparison of the designs "
        "on the simulator is the speed-control step-response table.",
    )
