"""The one-run commands: ``pathbench simulate`` (one closed-loop job), ``pathbench score``
(a recorded drive scored as a run) and ``pathbench demo`` (every tracker on every course)
(thin: parse, call the library, render). Registered on the app in :mod:`pathbench.cli.app`."""

from __future__ import annotations

from pathlib import Path as FsPath
from typing import TYPE_CHECKING

import typer

from pathbench.cli.args import parse_assignments, simulate_spec
from pathbench.cli.help import KV
from pathbench.cli.render import console, metrics_table, say, show
from pathbench.core.errors import ConfigError

if TYPE_CHECKING:
    from pathbench.sim.loop import SimResult
    from pathbench.sim.runspec import RunSpec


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
    _show_run(spec, run(spec), tracker, speed_kmh, plot, out)


def _show_run(
    spec: RunSpec,
    res: SimResult,
    tracker: str,
    speed_kmh: float,
    plot: FsPath | None,
    out: FsPath | None,
) -> None:
    """Print a run's metrics and its job id; write its trace and its figure if asked."""
    veh, crs = spec.vehicle, spec.course
    title = f"{tracker} on {crs.name} at {speed_kmh:g} km/h ({veh.name})"
    show(metrics_table(f"{title}: {res.status} — {res.reason}", res.metrics))
    # no steps/s: one short run's rate holds its warm-up (make bench measures the speed)
    say(
        f"{res.steps:,} steps of {spec.sim.dt:g} s ({res.steps * spec.sim.dt:.2f} s simulated); "
        f"job id {spec.job_id} (the same run in a campaign has this id)"
    )
    if out is not None:
        from pathbench.results.files import write_trace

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


def score(
    drive: FsPath = typer.Argument(
        ..., metavar="DRIVE", help="Drive file: CSV or Parquet with t, x, y, yaw."
    ),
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
    if results is not None:  # refused before the drive is scored, not after
        from pathbench.results.lock import FolderBusy, read_holder

        if (holder := read_holder(results)) is not None:
            raise FolderBusy.of(results, holder, "score the drive into it when that run ends")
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
