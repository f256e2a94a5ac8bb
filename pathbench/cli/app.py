"""Command-line interface (thin: parse, call the library, render).

Bad input prints one line ``pathbench: error: <file:line: key: message (hint)>``
and exits with code 2; ``--debug`` shows the traceback instead.
"""

from __future__ import annotations

import math
import sys
import traceback
from pathlib import Path as FsPath
from typing import Any

import typer

from pathbench import __version__
from pathbench.cli import analyze as cli_analyze
from pathbench.cli import setup as cli_init
from pathbench.cli import speed as cli_speed
from pathbench.cli.args import parse_assignments, simulate_spec
from pathbench.cli.help import KV, HelpedTyper
from pathbench.cli.render import (
    RichProgress,
    TuningLines,
    console,
    evaluations_table,
    fmt,
    is_study,
    metrics_table,
    new_table,
    print_summary,
    say,
    show,
    show_grid,
    show_study,
    tuned_table,
)
from pathbench.core.errors import ConfigError, PathbenchError

_STATE = {"debug": False}


class _App(HelpedTyper):
    """Typer app that renders pathbench errors as one line with exit code 2."""

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        debug = "--debug" in sys.argv[1:]
        try:
            return super().__call__(*args, **kwargs)
        except PathbenchError as exc:
            if debug or _STATE["debug"]:
                traceback.print_exc()
            sys.stderr.write(f"pathbench: error: {exc}\n")
            sys.exit(exc.exit_code)


app = _App(
    name="pathbench",
    help="Benchmark path-tracking controllers for Ackermann-steered vehicles.",
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    # plain click help: rich markup would eat the units in brackets ("[km/h]")
    rich_markup_mode=None,
)
vehicle_app = HelpedTyper(
    group="vehicle",
    help="Inspect and exercise vehicle models.",
    no_args_is_help=True,
    rich_markup_mode=None,
)
app.add_typer(vehicle_app, name="vehicle")


def _version(value: bool) -> None:
    if value:
        console.print(f"pathbench {__version__}")
        raise typer.Exit()


@app.callback()
def _main(
    debug: bool = typer.Option(False, "--debug", help="Show tracebacks for errors."),
    version: bool = typer.Option(
        False, "--version", callback=_version, is_eager=True, help="Print the version."
    ),
) -> None:
    _STATE["debug"] = debug


# ------------------------------------------------------------------ simulate
@app.command()
def simulate(
    course: str = typer.Option(..., "--course", "-c", help="Course name or file."),
    speed_kmh: float = typer.Option(..., "--speed-kmh", "-v", help="Reference speed [km/h]."),
    tracker: str = typer.Option(..., "--tracker", "-t", help="Lateral tracker name."),
    set_: list[str] = typer.Option(None, "--set", metavar=KV, help="Tracker parameter."),
    vehicle: str = typer.Option("e2o", "--vehicle", help="Vehicle preset or YAML file."),
    vset: list[str] = typer.Option(None, "--vset", metavar=KV, help="Vehicle field (SI)."),
    speed_controller: str = typer.Option("pid", "--speed-controller", help="Speed controller."),
    speed_set: list[str] = typer.Option(
        None, "--speed-set", metavar=KV, help="Speed-controller parameter."
    ),
    sim_set: list[str] = typer.Option(
        None,
        "--sim",
        metavar=KV,
        help="Simulation setting, as in a campaign's sim: section (e.g. dt=0.005, "
        "control_hz=25, initial_offset=0.5, initial_heading_deg=5, model=kinematic, "
        "start=standing).",
    ),
    estimator: str = typer.Option("truth", "--estimator", help="truth or ekf."),
    sensor_set: list[str] = typer.Option(
        None, "--sensor", metavar=KV, help="Sensor or EKF setting (SI)."
    ),
    road_set: list[str] = typer.Option(
        None,
        "--road",
        metavar=KV,
        help="Road disturbance, as in a campaign's road: section (e.g. bank_deg=2, "
        "wind_force_n=100, gust_std_n=200).",
    ),
    seed: int = typer.Option(0, "--seed", help="Seed of sensor noise and road disturbances."),
    profile: str | None = typer.Option(
        None,
        "--profile",
        help="Speed profile around --speed-kmh (e.g. curvature: the speed "
        "as a cap, limited by the path's curvature); default constant.",
    ),
    profile_set: list[str] = typer.Option(
        None, "--profile-set", metavar=KV, help="Speed-profile parameter (e.g. a_lat_max=2.5)."
    ),
    plot: FsPath | None = typer.Option(None, "--plot", help="Write a PNG of the run."),
    out: FsPath | None = typer.Option(None, "--out", help="Write the trace as Parquet."),
) -> None:
    """Run one closed-loop job and print its metrics."""
    from pathbench.sim.loop import simulate as run

    spec = simulate_spec(
        course=course,
        speed_kmh=speed_kmh,
        tracker=tracker,
        set_=set_,
        vehicle=vehicle,
        vset=vset,
        speed_controller=speed_controller,
        speed_set=speed_set,
        sim_set=sim_set,
        estimator=estimator,
        sensor_set=sensor_set,
        road_set=road_set,
        seed=seed,
        profile=profile,
        profile_set=profile_set,
    )
    veh = spec.vehicle
    res = run(spec)
    crs = spec.course
    title = f"{tracker} on {crs.name} at {speed_kmh:g} km/h ({veh.name})"
    show(metrics_table(f"{title}: {res.status} — {res.reason}", res.metrics))
    # no steps/s: one short run's rate holds its warm-up (make bench measures the speed)
    say(
        f"{res.steps:,} steps of {spec.sim.dt:g} s ({res.steps * spec.sim.dt:.2f} s simulated); "
        f"job id {spec.job_id} (the same run in a campaign has this id)"
    )
    if out is not None:
        from pathbench.results.store import write_trace

        write_trace(
            out,
            res.trace,
            {"course": crs.name, "tracker": tracker, "speed_kmh": speed_kmh, "vehicle": veh.name},
        )
        console.print(f"trace written to {out}")
    if plot is not None:
        from pathbench.plots.runs import job_figure, save

        save(job_figure(res.trace, crs.path, title), plot)
        console.print(f"plot written to {plot}")


@app.command()
def score(
    drive: FsPath = typer.Argument(..., help="Drive file: CSV or Parquet with t, x, y, yaw."),
    course: str = typer.Option(..., "--course", "-c", help="Course name or file it drove."),
    speed_kmh: float | None = typer.Option(None, "--speed-kmh", help="Reference speed [km/h]."),
    yaw_deg: bool = typer.Option(False, "--yaw-deg", help="The yaw column is in degrees."),
    column: list[str] = typer.Option(
        None,
        "--column",
        metavar="NAME=SOURCE",
        help="Read the file's column SOURCE as NAME (e.g. yaw=psi).",
    ),
    results: FsPath | None = typer.Option(
        None, "--results", help="Append the drive to this results folder (source: external)."
    ),
    label: str | None = typer.Option(
        None, "--label", help="Name of the drive in results (default: the file name)."
    ),
    plot: FsPath | None = typer.Option(None, "--plot", help="Write a PNG of the drive."),
) -> None:
    """Score a recorded drive with the metrics of simulated jobs."""
    from pathbench.model.courses import load_course
    from pathbench.studies.score import external_job, score_drive

    if speed_kmh is not None and not speed_kmh > 0:
        raise ConfigError(f"must be > 0, got {speed_kmh:g}", key="--speed-kmh")
    crs = load_course(course)
    if results is not None and not (results / "manifest.json").is_file():
        raise ConfigError(
            "not a results folder (no manifest.json)",
            file=str(results),
            hint="run a campaign into it first, e.g. pathbench run campaigns/paper.yaml",
        )
    mapping = {k: str(v) for k, v in parse_assignments(column, "--column").items()}
    res = score_drive(drive, crs, speed_kmh=speed_kmh, yaw_deg=yaw_deg, columns=mapping)
    show(metrics_table(f"{drive} on {crs.name}: {res.trace.meta['reason']}", res.metrics))
    if plot is not None:
        from pathbench.plots.runs import job_figure, save

        save(job_figure(res.trace, crs.path, f"{drive.name} on {crs.name}"), plot)
        console.print(f"plot written to {plot}")
    if results is not None:
        from pathbench.results.store import ResultsDir, add_external

        job = external_job(res, label or drive.stem, speed_kmh)
        rows = add_external(ResultsDir(results), job, res)
        console.print(f"added to {results} as job {job.job_id} ({rows} rows in metrics.parquet)")


# ------------------------------------------------------------------ campaigns
@app.command()
def run(
    campaign: FsPath = typer.Argument(..., help="Campaign YAML file or built-in campaign name."),
    out: FsPath | None = typer.Option(None, "--out", "-o", help="Results folder."),
    jobs: int | None = typer.Option(None, "-j", "--jobs", help="Workers (default: all cores)."),
    executor: str = typer.Option("process", "--executor", help="serial, process or dask."),
    address: str | None = typer.Option(None, "--address", help="Dask scheduler address."),
    only: list[str] = typer.Option(
        None, "--only", metavar="AXIS=VALUE", help="Run only these jobs (repeatable)."
    ),
    rerun_failed: bool = typer.Option(False, "--rerun-failed", help="Run failed jobs again."),
    force: bool = typer.Option(False, "--force", help="Run into a folder of another campaign."),
    job_timeout: float | None = typer.Option(None, "--job-timeout", help="Wall limit per job [s]."),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="No progress bar."),
    traces: str | None = typer.Option(
        None,
        "--traces",
        help="Which runs keep their trace: all, failed, none or sample:N "
        "(default: the campaign's traces:, else all up to 1000 jobs).",
    ),
) -> None:
    """Run a campaign and write its results (resumable).

    Expands the campaign into jobs, runs them in parallel and writes Parquet metrics and
    traces; a rerun runs only what is missing.
    """
    from pathbench.campaign.schema import load_campaign
    from pathbench.campaign.trace_policy import parse
    from pathbench.execution.runner import parse_only, run_campaign

    camp = load_campaign(campaign)
    policy = parse(traces, "--traces") if traces is not None else None
    if jobs is not None and jobs < 1:
        raise ConfigError(f"must be >= 1, got {jobs}", key="-j")
    if job_timeout is not None and not job_timeout > 0:
        raise ConfigError(f"must be > 0, got {job_timeout:g}", key="--job-timeout")
    target = out or FsPath("results") / camp.name
    if not quiet:
        console.print(f"campaign {camp.name}: {len(camp)} jobs → {target}")
    try:
        summary = run_campaign(
            camp,
            target,
            executor=executor,
            workers=jobs,
            address=address,
            only=parse_only(only),
            rerun_failed=rerun_failed,
            force=force,
            job_timeout_s=job_timeout,
            progress=RichProgress(quiet),
            traces=policy,
        )
    except KeyboardInterrupt:
        sys.stderr.write("pathbench: interrupted; finished jobs are saved, rerun to resume\n")
        raise typer.Exit(130) from None
    print_summary(summary, quiet)
    raise typer.Exit(summary.exit_code)


@app.command()
def validate(
    campaign: FsPath = typer.Argument(..., help="Campaign YAML file or built-in campaign name."),
) -> None:
    """Check a campaign or a study without running it.

    Shows a campaign's job count and axes, or a study's trackers, gain ranges and runs.
    """
    from pathbench.campaign.schema import load_campaign

    if is_study(campaign):
        show_study(campaign)
        return
    camp = load_campaign(campaign)
    tbl = new_table(f"campaign {camp.name}: {len(camp)} jobs", "axis", "n", "values", "unit")
    for axis, values in camp.axes.items():
        shown = ", ".join(fmt(v) for v in values[:12]) + (" …" if len(values) > 12 else "")
        tbl.add_row(axis, str(len(values)), shown, camp.units.get(axis, ""))
    if camp.description:
        tbl.caption = camp.description
    show(tbl)
    if camp.duplicates:
        console.print(f"{camp.duplicates} duplicate jobs collapsed")
    console.print(f"{len(camp)} jobs")


@app.command()
def report(
    results: FsPath = typer.Argument(..., help="Results folder (with metrics.parquet)."),
    fmt: str = typer.Option("both", "--format", help="html, md or both."),
    out: FsPath | None = typer.Option(
        None, "--out", help="Output folder (default RESULTS/report)."
    ),
    claims: list[FsPath] = typer.Option(
        None,
        "--claims",
        metavar="FILE",
        help="Claims file to check (default: the campaign's claims:).",
    ),
) -> None:
    """Build the report of a results folder.

    Figures, tables, findings and claims, as HTML, Markdown or both.
    """
    from pathbench.report.build import build_report

    rep = build_report(results, out, fmt, claims=list(claims or []))
    for f in rep.files:
        console.print(f"wrote {f}")
    console.print(f"{len(rep.figures)} figures in {rep.out}")
    if rep.missing:
        console.print(f"{rep.missing} jobs of the campaign have no results yet")


@app.command()
def tune(
    campaign: FsPath = typer.Argument(..., help="Base campaign (courses, speeds, settings)."),
    tracker: str = typer.Option(..., "--tracker", "-t", help="Tracker to tune."),
    sweep: list[str] = typer.Option(
        None, "--sweep", metavar="GAIN=SPEC", help="A grid: GAIN=lo:hi:n | a,b,c | lo:hi:n:log."
    ),
    budget: int | None = typer.Option(
        None,
        "--budget",
        help="Instead of a grid: this many evaluations of the equal-budget "
        "optimiser over the tracker's declared gain ranges.",
    ),
    population: int = typer.Option(5, "--population", help="Optimiser points per generation."),
    seed: int = typer.Option(0, "--seed", help="Optimiser seed."),
    objective: str = typer.Option("rms_cte", "--objective", help="Metric to minimise."),
    by: str = typer.Option("course,speed_kmh", "--by", help="Group best gains by these axes."),
    out: FsPath | None = typer.Option(None, "--out", "-o", help="Results folder."),
    jobs: int | None = typer.Option(None, "-j", "--jobs", help="Workers (default: all cores)."),
    executor: str = typer.Option("process", "--executor", help="serial, process or dask."),
    address: str | None = typer.Option(None, "--address", help="Dask scheduler address."),
    refine: bool = typer.Option(False, "--refine", help="Bounded optimisation after the grid."),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="No progress bar."),
) -> None:
    """Tune a tracker's gains on a campaign's courses and speeds.

    With --sweep: a grid of gains, and the best per cell and the robust choice over all.
    With --budget: that many evaluations of the optimiser every tracker gets in a study.
    """
    from pathbench.campaign.schema import load_campaign
    from pathbench.studies.grid import parse_sweep
    from pathbench.studies.grid import tune as run_tune

    base = load_campaign(campaign)
    if budget is not None:
        if sweep:
            raise ConfigError(
                "give --sweep (a grid) or --budget (the optimiser), not both", key="--budget"
            )
        _tune_budget(
            base,
            tracker,
            budget,
            population,
            seed,
            out,
            quiet,
            executor=executor,
            workers=jobs,
            address=address,
        )
        return
    if not sweep:
        raise ConfigError("give at least one --sweep GAIN=SPEC, or --budget N", key="--sweep")
    sweeps = dict(parse_sweep(s) for s in sweep)
    groups = [b.strip() for b in by.split(",") if b.strip()]
    sel, _dest = run_tune(
        base,
        tracker,
        sweeps,
        objective=objective,
        by=groups,
        out=out,
        refine=refine,
        executor=executor,
        workers=jobs,
        address=address,
        progress=RichProgress(quiet),
    )
    show_grid(sel, tracker, groups, objective)
    from pathbench.campaign.schema import variant_fixed

    console.print(sel.snippet(tracker, variant_fixed(base, tracker)), markup=False, highlight=False)
    console.print("wrote " + ", ".join(str(f) for f in sel.files))


def _tune_budget(
    base: Any,
    tracker: str,
    budget: int,
    population: int,
    seed: int,
    out: FsPath | None,
    quiet: bool,
    **run_kwargs: Any,
) -> None:
    from pathbench.core.config import build
    from pathbench.studies.optimiser import TuneSettings, tune_budget

    settings = build(
        TuneSettings, {"budget": budget, "population": population, "seed": seed}, prefix="-"
    )
    if not quiet:
        say(f"tuning {tracker}: {budget} evaluations, {settings.population} a generation")
    gen = None if quiet else TuningLines()
    res, dest = tune_budget(base, tracker, settings, out=out, on_generation=gen, **run_kwargs)
    show(evaluations_table(res))
    best = res.best
    bound = ", ".join(f"{k} at its {v} bound" for k, v in res.at_bound.items())
    console.print(
        f"best: {', '.join(f'{k}={v:g}' for k, v in best.gains.items())}"
        + (f" ({bound})" if bound else ""),
        markup=False,
    )
    from pathbench.campaign.schema import variant_fixed

    entry = [f"{k}: {v}" for k, v in variant_fixed(base, tracker).items()]
    entry += [f"{k}: {v:g}" for k, v in best.gains.items()]
    console.print(
        f"trackers:\n  {tracker}: {{" + ", ".join(entry) + "}", markup=False, highlight=False
    )
    console.print(f"wrote {dest / 'tune.parquet'}", markup=False)


@app.command()
def study(
    file: FsPath = typer.Argument(..., help="Study YAML file (a campaign with a study section)."),
    out: FsPath | None = typer.Option(None, "--out", "-o", help="Results folder."),
    jobs: int | None = typer.Option(None, "-j", "--jobs", help="Workers (default: all cores)."),
    executor: str = typer.Option("process", "--executor", help="serial, process or dask."),
    address: str | None = typer.Option(None, "--address", help="Dask scheduler address."),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="No progress bar."),
) -> None:
    """Tune every tracker alike, then test the tuned gains.

    Tunes each tracker with the same budget on the training set, then runs the tuned gains
    on held-out courses and speeds, nominal and perturbed (resumable).
    """
    from pathbench.studies.study import load_study, run_study

    st = load_study(file)
    if jobs is not None and jobs < 1:
        raise ConfigError(f"must be >= 1, got {jobs}", key="-j")
    target = out or FsPath("results") / st.name
    stage = (lambda _m: None) if quiet else say
    stage(
        f"study {st.name}: {len(st.trackers)} trackers, each tuned with "
        f"{st.tuning.budget} evaluations → {target}"
    )

    try:
        res = run_study(
            st,
            target,
            executor=executor,
            workers=jobs,
            address=address,
            progress=RichProgress(quiet),
            on_stage=stage,
            on_generation=None if quiet else TuningLines(),
        )
    except KeyboardInterrupt:
        sys.stderr.write("pathbench: interrupted; finished runs are saved, rerun to resume\n")
        raise typer.Exit(130) from None
    show(tuned_table(res.tuned, st.tuning.budget))
    console.print(
        f"study took {res.wall_s:.1f} s; wrote {target}/study.json, "
        f"{target}/tune.parquet, {target}/metrics.parquet",
        markup=False,
    )
    raise typer.Exit(res.evaluation.exit_code if res.evaluation else 0)


app.command()(cli_speed.identify)
app.command()(cli_speed.match)
app.command()(cli_analyze.analyze)
app.command()(cli_init.init)
app.command()(cli_init.numerics)


# ------------------------------------------------------------------ vehicle
@vehicle_app.command("show")
def vehicle_show(spec: str = typer.Argument(..., help="Preset name or vehicle YAML file.")) -> None:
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
    spec: str = typer.Argument(..., help="Preset name or vehicle YAML file."),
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
    from pathbench.results.store import table, write_parquet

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


# ------------------------------------------------------------------ list
app.command("list")(cli_init.list_)


# ------------------------------------------------------------------ demo
@app.command()
def demo(
    out: FsPath = typer.Option(FsPath("results/demo"), "--out", help="Output folder."),
    vehicle: str = typer.Option("e2o", "--vehicle", help="Vehicle preset or YAML file."),
    speeds: str = typer.Option("10,20,35", "--speeds-kmh", help="Comma-separated speeds [km/h]."),
    courses: str | None = typer.Option(
        None, "--courses", help="Comma-separated course names or files (default: all built in)."
    ),
) -> None:
    """Run every tracker on every course at each speed.

    Writes a cross-track error figure and a metrics table.
    """
    from pathbench.studies.demo import run_demo

    try:
        kmh = [float(s) for s in speeds.split(",") if s.strip()]
    except ValueError:
        raise ConfigError(f"expected numbers, got {speeds!r}", key="--speeds-kmh") from None
    names = [c.strip() for c in courses.split(",") if c.strip()] if courses else None
    summary = run_demo(out, vehicle, kmh, courses=names)
    console.print(summary)
