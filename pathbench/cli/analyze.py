"""``pathbench analyze``: the linear closed-loop analysis of a tracker (thin: parse, call
:mod:`pathbench.analysis.stability`, render). Registered on the app in :mod:`pathbench.cli.app`."""

from __future__ import annotations

import math
from pathlib import Path as FsPath
from typing import Any

import numpy as np
import typer
from rich.table import Table

from pathbench.cli.help import KV
from pathbench.cli.render import console, fmt, new_table, show
from pathbench.core.errors import ConfigError


def _say(line: str) -> None:
    console.print(line, markup=False, highlight=False)


def analyze(
    tracker: str = typer.Argument(..., metavar="TRACKER", help="Registered tracker name."),
    set_: list[str] = typer.Option(
        None, "--set", metavar=KV, help="Tracker parameter (repeatable)."
    ),
    vehicle: str = typer.Option("e2o", "--vehicle", help="Vehicle preset or file."),
    speeds: str = typer.Option("10:50:9", "--speed-kmh", help="Speeds [km/h]: V, A,B,C or A:B:N."),
    sweep: str | None = typer.Option(
        None, "--sweep", help="One parameter GAIN=SPEC, or extra_steer_delay=0:0.2:21 [s]."
    ),
    model: str = typer.Option("dynamic", "--model", help="Plant model: dynamic or kinematic."),
    curvature: float = typer.Option(0.0, "--curvature", help="Path curvature [1/m]."),
    control_hz: float = typer.Option(50.0, "--control-hz", help="Control rate [Hz]."),
    at: str | None = typer.Option(
        None, "--at", help="Point of the printed details and Bode plot: SPEED or SPEED,VALUE."
    ),
    color: str = typer.Option("rho", "--color", help="Map colour: rho, zeta or delay_margin."),
    check_: bool = typer.Option(False, "--check", help="Cross-check with the simulator."),
    every: int = typer.Option(1, "--check-every", help="Simulate every N-th grid point."),
    out: FsPath = typer.Option(FsPath("results/analyze"), "--out", help="Output folder."),
) -> None:
    """Analyse a tracker's linearised closed loop.

    Poles, margins and stability maps over speed (and one swept parameter), with an
    optional cross-check on the simulator.
    """
    from pathbench.analysis.stability import agreement, check
    from pathbench.analysis.stability import analyze as run_analysis
    from pathbench.cli.args import parse_assignments
    from pathbench.core.sweeps import parse_sweep
    from pathbench.model.vehicle_files import load_vehicle

    veh = load_vehicle(vehicle)
    params = parse_assignments(set_, "--set")
    vs = parse_sweep(f"speed={speeds}")[1] if any(c in speeds for c in ":,") else [float(speeds)]
    if min(vs) <= 0:
        raise ConfigError(f"speeds must be > 0 km/h, got {min(vs):g}", key="--speed-kmh")
    if not control_hz > 0:
        raise ConfigError(f"must be > 0, got {control_hz:g}", key="--control-hz")
    if color not in ("rho", "zeta", "delay_margin"):
        raise ConfigError(
            f"unknown colour '{color}'", key="--color", hint="rho, zeta or delay_margin"
        )
    sw = parse_sweep(sweep) if sweep else None
    an = run_analysis(
        tracker,
        params=params,
        vehicle=veh,
        speeds_kmh=vs,
        sweep=sw,
        kappa=curvature,
        model=model,
        control_period=1.0 / control_hz,
    )
    if check_:
        an = check(an, every=max(every, 1))
    files = an.write(out, color=color)
    _print_boundary(an)
    files += _details(tracker, params, veh, vs, sw, at, curvature, model, control_hz, out)
    if check_:
        ok, n = agreement(an)
        _say(
            f"simulator check: {ok} of {n} simulated points away from the boundary fall on "
            "the predicted side" + (f" ({ok / n:.1%})" if n else "")
        )
    _say(
        "not modelled: the steering rate limit and angle limit, tyre saturation, MPC's "
        "constraints (the linear model is about the equilibrium)"
    )
    _say("wrote " + ", ".join(str(f) for f in files))


def _details(
    tracker: str,
    params: dict,
    veh: Any,
    vs: list[float],
    sw: Any,
    at: str | None,
    curvature: float,
    model: str,
    control_hz: float,
    out: FsPath,
) -> list[FsPath]:
    """Print the analysis at one point (``--at``, default the middle of the grid) and draw
    its loop's Bode plot; the files written."""
    from pathbench.analysis.linear import analyze_point, frequency_response
    from pathbench.plots.analysis import loop_response
    from pathbench.plots.runs import save

    files: list[FsPath] = []
    # the details at one point
    v_at = vs[len(vs) // 2]
    val = sw[1][len(sw[1]) // 2] if sw else None
    if at:
        parts = [float(x) for x in at.split(",")]
        v_at, val = parts[0], (parts[1] if len(parts) > 1 else val)
    p = dict(params)
    extra = 0.0
    if sw and sw[0] == "extra_steer_delay":
        extra = float(val)
    elif sw:
        p[sw[0]] = val
    r = analyze_point(
        tracker,
        p,
        veh,
        v_at / 3.6,
        kappa=curvature,
        model=model,
        control_period=1.0 / control_hz,
        extra_delay=extra,
    )
    where = f"{v_at:g} km/h" + (f", {sw[0]} = {val:g}" if sw else "")
    if r["stable"]:
        detail = (
            f"gain margin {fmt(r['gain_margin'])}, phase margin "
            f"{fmt(r['phase_margin_deg'])}°, delay margin {fmt(r['delay_margin'])} s; "
            f"linear steady-state cte {fmt(r['ss_cte'])} m"
        )
    else:
        detail = f"phase margin {fmt(r['phase_margin_deg'])}° (an unstable loop)"
    _say(
        f"at {where}: {'stable' if r['stable'] else 'UNSTABLE'} (spectral radius "
        f"{r['rho']:.4f}); dominant pole ζ = {fmt(r['zeta'])}, ωn = {fmt(r['wn'])} rad/s; "
        f"{detail}; law fit residual {r['fit_residual']:.1e}"
    )
    z = sorted((p_ for p_ in r["poles"] if abs(p_) > 1e-9), key=abs, reverse=True)
    _say(
        "closed-loop poles (discrete, largest first; continuous equivalents ln z / T in "
        "brackets): "
        + ", ".join(f"{_c(p_)} ({_c(np.log(complex(p_)) * control_hz)})" for p_ in z[:8])
        + (" …" if len(z) > 8 else "")
    )
    if r["loop"] is not None:
        w = np.logspace(-2, math.log10(math.pi * control_hz * 0.999), 600)
        save(
            loop_response(
                w,
                frequency_response(r["loop"], w),
                title=f"{tracker}, loop at the steering command, {where}",
            ),
            FsPath(out) / "loop_bode.png",
        )
        files.append(FsPath(out) / "loop_bode.png")
    return files


def _c(z: complex) -> str:
    z = complex(z)
    return f"{z.real:.4g}" if abs(z.imag) < 1e-12 else f"{z.real:.4g}{z.imag:+.4g}j"


#: the columns of the stability table over speed, and their headers (units from
#: :data:`pathbench.analysis.stability.COLUMNS`, the units of analyze.parquet)
_SHOWN = {
    "speed_kmh": "speed",
    "stable": "stable",
    "rho": "rho",
    "zeta": "ζ",
    "phase_margin_deg": "phase margin",
    "delay_margin": "delay margin",
}


def _head(col: str, label: str, unit: str) -> str:
    return f"{label} [{unit}]" if unit and col != "stable" else label


def _print_boundary(an: Any) -> None:
    show(stability_table(an))


def stability_table(an: Any) -> Table:
    """The table of an :class:`~pathbench.analysis.stability.Analysis`: per speed its stability,
    spectral radius, damping and margins, or (with a sweep) the stable range of the swept
    parameter; every header with its unit."""
    from pathbench.analysis.stability import COLUMNS, DELAY
    from pathbench.control.trackers import TRACKERS
    from pathbench.core.config import field_unit

    if an.sweep is None:
        tbl = new_table(
            f"{an.tracker}: stability over speed",
            *(_head(c, h, COLUMNS[c][0]) for c, h in _SHOWN.items()),
        )
        for _, r in an.table.iterrows():
            cells = [fmt(r["speed_kmh"]), "yes" if r["stable"] else "NO", f"{r['rho']:.4f}"]
            cells += [fmt(r[k]) for k in ("zeta", "phase_margin_deg", "delay_margin")]
            tbl.add_row(*cells)
    else:
        unit = (
            COLUMNS[DELAY][0]
            if an.sweep == DELAY
            else field_unit(TRACKERS.get(an.tracker).Params, an.sweep)
        )
        tbl = new_table(
            f"{an.tracker}: stable range of {an.sweep} per speed",
            _head("speed_kmh", "speed", COLUMNS["speed_kmh"][0]),
            _head(an.sweep, "stable from", unit),
            _head(an.sweep, "stable to", unit),
        )
        for _, r in an.boundary().iterrows():
            tbl.add_row(fmt(r["speed_kmh"]), fmt(r["stable_from"]), fmt(r["stable_to"]))
    return tbl
