"""``pathbench vehicle``: a vehicle's parameters (``show``) and an open-loop steer step
(``step-steer``) (thin: parse, call the library, render). The group is added to the app in
:mod:`pathbench.cli.app`."""

from __future__ import annotations

import math
from pathlib import Path as FsPath

import typer

from pathbench.cli.help import HelpedTyper
from pathbench.cli.render import console, fmt, new_table, show
from pathbench.core.errors import ConfigError

vehicle_app = HelpedTyper(
    group="vehicle",
    help="Inspect and exercise vehicle models.",
    no_args_is_help=True,
    rich_markup_mode=None,
)


@vehicle_app.command("show")
def vehicle_show(
    spec: str = typer.Argument(..., metavar="SPEC", help="Preset name or vehicle YAML file."),
) -> None:
    """Print a vehicle's parameters and derived figures."""
    import dataclasses

    from pathbench.model.vehicle.params import VehicleParams
    from pathbench.model.vehicle_files import load_vehicle

    veh = load_vehicle(spec)
    tbl = new_table(f"vehicle {veh.name}", "parameter", "value", "unit", "meaning")
    for f in dataclasses.fields(VehicleParams):
        tbl.add_row(
            f.name,
            fmt(getattr(veh, f.name)),
            f.metadata.get("unit", ""),
            f.metadata.get("doc", ""),
        )
    tbl.add_section()
    for name, (value, unit, meaning) in veh.derived().items():
        tbl.add_row(name, "-" if value is None else fmt(value), unit, f"derived: {meaning}")
    tbl.add_row("max_steer", fmt(math.degrees(veh.max_steer)), "deg", "max_steer in degrees")
    show(tbl)


@vehicle_app.command("step-steer")
def vehicle_step_steer(
    spec: str = typer.Argument(..., metavar="SPEC", help="Preset name or vehicle YAML file."),
    speed_kmh: float = typer.Option(..., "--speed-kmh", help="Forward speed [km/h]."),
    steer_deg: float = typer.Option(..., "--steer-deg", help="Road-wheel steer step [deg]."),
    duration: float = typer.Option(5.0, "--duration", help="Duration [s]."),
    out: FsPath = typer.Option(..., "--out", help="Trace Parquet file to write."),
    ideal_steer: bool = typer.Option(
        False,
        "--ideal-steer",
        help="Steering follows the command at once (no delay, deadband, lag or rate limit).",
    ),
    tire: str | None = typer.Option(None, "--tire", help="Override the tyre model."),
    model: str = typer.Option("dynamic", "--model", help="dynamic or kinematic."),
    dt: float = typer.Option(0.01, "--dt", help="Integration step [s]."),
) -> None:
    """Drive an open-loop steer step at constant speed.

    Writes the trace in SI units and prints the final yaw rate beside linear steady-state
    theory.
    """
    from pathbench.core.config import build
    from pathbench.model.vehicle.maneuvers import STEP_STEER_UNITS, step_steer
    from pathbench.model.vehicle.params import VehicleParams
    from pathbench.model.vehicle_files import load_vehicle
    from pathbench.results.files import table, write_parquet

    veh = load_vehicle(spec)
    if tire is not None:
        veh = build(VehicleParams, {"tire": tire}, prefix="--tire", base=veh)
    if model not in ("dynamic", "kinematic"):
        raise ConfigError(f"unknown model '{model}'", key="--model", hint="dynamic or kinematic")
    if speed_kmh < 0 or duration <= 0 or dt <= 0:
        raise ConfigError("need --speed-kmh >= 0, --duration > 0 and --dt > 0")
    res = step_steer(
        veh,
        speed_kmh / 3.6,
        math.radians(steer_deg),
        duration,
        dt=dt,
        ideal_steer=ideal_steer,
        model=model,
    )  # type: ignore[arg-type]
    write_parquet(out, table(res, STEP_STEER_UNITS, metadata={"vehicle": veh.name}))
    v = speed_kmh / 3.6
    r_end = res["yaw_rate"][-1]
    console.print(
        f"final yaw rate {r_end:.5f} rad/s, lateral acceleration {res['lat_accel'][-1]:.3f} m/s^2; "
        f"linear steady-state theory r/δ = v/(L + K_us v²) = "
        f"{veh.yaw_rate_gain(v) * math.radians(steer_deg):.5f} rad/s"
    )
    console.print(f"trace written to {out}")
