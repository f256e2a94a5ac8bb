"""The speed-control commands: ``pathbench identify`` and ``pathbench match`` (thin: parse,
call the library, render). Registered on the app in :mod:`pathbench.cli.app`."""

from __future__ import annotations

from pathlib import Path as FsPath
from typing import Any

import typer
from rich.table import Table

from pathbench.cli.render import RichProgress, console, fmt, new_table, print_summary, show
from pathbench.core.errors import ConfigError


def _say(line: str) -> None:
    console.print(line, markup=False, highlight=False)


def _show_identification(res) -> None:
    tbl = new_table(
        f"identified throttle → speed ({res.source})",
        "model",
        "parameters (± 95 % half-width)",
        "R²",
        "BIC",
        "",
    )
    for row in res.model_rows():
        tbl.add_row(*row)
    show(tbl)
    for line in res.summary_lines():
        _say(line)
    _say(res.snippet())
    _say("wrote " + ", ".join(str(f) for f in res.files))


def identify(
    vehicle: str | None = typer.Option(
        None,
        "--vehicle",
        help="Vehicle preset or file: excited on the simulator, and the plant the designed "
        "gains are checked on (default e2o; with --csv the check runs only if given).",
    ),
    input_: str = typer.Option(
        "square",
        "--input",
        help="square, sine, or square,sine: identify from each, design "
        "from each and run the designs side by side (a campaign in --out).",
    ),
    amplitude: float = typer.Option(0.05, "--amplitude", help="Throttle amplitude [-]."),
    period: float = typer.Option(10.0, "--period", help="Input period [s]."),
    duration: float = typer.Option(60.0, "--duration", help="Experiment length [s]."),
    v0_kmh: float = typer.Option(20.0, "--v0-kmh", help="Start speed [km/h]."),
    noise: float = typer.Option(0.02, "--noise", help="Speed measurement noise (std) [m/s]."),
    csv: FsPath | None = typer.Option(None, "--csv", help="Measured log (t,throttle,speed)."),
    target_kmh: float = typer.Option(20.0, "--target-kmh", help="Design step 0 → target."),
    rise_time: float = typer.Option(4.0, "--rise-time", help="Wanted 10–90 % rise time [s]."),
    claims: FsPath | None = typer.Option(
        None, "--claims", help="Claims file the comparison's report checks (square,sine)."
    ),
    jobs: int | None = typer.Option(None, "-j", "--jobs", help="Workers for the comparison."),
    out: FsPath = typer.Option(FsPath("results/identify"), "--out", help="Output folder."),
) -> None:
    """Identify the throttle → speed plant and design PID gains on it.

    Excites the simulator (or reads a measured log), fits the models, says what is not
    identifiable, designs gains for the wanted rise time and checks them on the simulator.
    """
    from pathbench.longitudinal.compare import compare_inputs, parse_inputs
    from pathbench.longitudinal.identify import identify_plant

    for name, val in (
        ("--period", period),
        ("--duration", duration),
        ("--rise-time", rise_time),
        ("--target-kmh", target_kmh),
    ):
        if not val > 0:
            raise ConfigError(f"must be > 0, got {val:g}", key=name)
    if noise < 0:
        raise ConfigError(f"must be >= 0, got {noise:g}", key="--noise")
    inputs = parse_inputs(input_)
    kw = {
        "amplitude": amplitude,
        "period": period,
        "duration": duration,
        "v0_kmh": v0_kmh,
        "noise": noise,
        "target_kmh": target_kmh,
        "rise_time": rise_time,
    }
    if len(inputs) == 1:
        _show_identification(
            identify_plant(vehicle=vehicle, input_=inputs[0], csv=csv, out=out, **kw)
        )
        return
    run_kwargs = {"workers": jobs, "progress": RichProgress(True)}
    res = compare_inputs(
        inputs, out, vehicle=vehicle, claims=claims, csv=csv, run_kwargs=run_kwargs, **kw
    )
    for r in res.designs.values():
        _show_identification(r)
    print_summary(res.summary, True)
    _say(
        f"ran the designs ({res.campaign_file}) into {out}; `pathbench report {out}` "
        "compares them (rise, settling, overshoot, throttle activity)"
    )
    raise typer.Exit(res.summary.exit_code)


def match(
    campaign: FsPath = typer.Argument(..., metavar="CAMPAIGN", help="Campaign YAML file."),
    reference: str = typer.Option(..., "--reference", help="Speed-controller label to match."),
    controller: str = typer.Option("pid", "--controller", help="Speed controller to tune."),
    label: str = typer.Option("pid_matched", "--label", help="Name of the matched variant."),
    budget: int = typer.Option(60, "--budget", help="Closed-loop evaluations."),
    seed: int = typer.Option(0, "--seed", help="Seed of the optimiser."),
    write: FsPath | None = typer.Option(
        None, "--write", help="Write the variant as a campaign fragment (for include:)."
    ),
) -> None:
    """Tune a fixed speed controller to a reference's step response.

    The matched baseline of a robustness comparison: a fixed controller with the
    reference's settling and rise time on the nominal car.
    """
    import yaml

    from pathbench.campaign.schema import load_campaign
    from pathbench.longitudinal.matched import match_speed_controller

    camp = load_campaign(campaign)
    m = match_speed_controller(camp, reference, controller, budget=budget, seed=seed)
    show(match_table(m, label))
    for g in m.at_bound():
        lo, hi = m.box[g]
        _say(f"warning: {g} = {m.gains[g]:.4g} is at an end of its range [{lo:g}, {hi:g}]")
    _say(yaml.safe_dump({"speed_controller": {label: m.entry()}}, sort_keys=False).rstrip())
    if write is not None:
        cmd = (
            f"pathbench match {campaign} --reference {reference} --controller {controller} "
            f"--label {label} --budget {budget} --seed {seed} --write {write}"
        )
        _write_fragment(write, label, m.entry(), cmd)
        _say(f"wrote {write}")


def match_table(m: Any, label: str) -> Table:
    """The reference's nominal step figures beside the matched controller's (``label``), each
    header with its unit (:data:`pathbench.sim.metrics.METRICS`)."""
    from pathbench.longitudinal.matched import FIGURES
    from pathbench.sim.metrics import METRICS

    tbl = new_table(
        f"{m.controller} matched to {m.reference} on the nominal car ({m.budget} "
        f"evaluations, J = {fmt(m.objective)}; settling time "
        f"{m.relative_error():+.1%})",
        "speed controller",
        *(f"{k} [{METRICS.get(k).unit}]" for k in FIGURES),
    )
    tbl.add_row(m.reference, *(fmt(m.reference_step[k]) for k in FIGURES))
    tbl.add_row(label, *(fmt(m.step[k]) for k in FIGURES))
    return tbl


def _write_fragment(path: FsPath, label: str, entry: dict, command: str) -> None:
    """Put ``label`` into the campaign fragment ``path``, keeping its other variants and the
    command that generated each."""
    import yaml

    from pathbench.results.files import write_text

    entries: dict[str, dict] = {}
    commands: dict[str, str] = {}
    if path.is_file():
        for line in path.read_text(encoding="utf-8").splitlines():
            if line.startswith("# generated by: "):
                cmd = line[len("# generated by: ") :]
                commands[cmd.split(" --label ")[1].split()[0]] = cmd
        entries = (yaml.safe_load(path.read_text(encoding="utf-8")) or {}).get(
            "speed_controller", {}
        )
    entries[label] = entry
    commands[label] = command
    head = "".join(f"# generated by: {commands[k]}\n" for k in entries if k in commands)
    head += "# (make matched); tests/test_matched.py checks that it is current\n"
    write_text(path, head + yaml.safe_dump({"speed_controller": entries}, sort_keys=False))
