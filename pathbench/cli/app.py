"""Command-line interface (thin: parse, call the library, render).

Bad input prints one line ``pathbench: error: <file:line: key: message (hint)>``
and exits with code 2; ``--debug`` shows the traceback instead.
"""

from __future__ import annotations

import sys
import traceback
import warnings
from pathlib import Path as FsPath
from typing import Any

import typer

from pathbench import __version__
from pathbench.cli import analyze as cli_analyze
from pathbench.cli import evaluate as cli_evaluate
from pathbench.cli import runs as cli_runs
from pathbench.cli import setup as cli_init
from pathbench.cli import speed as cli_speed
from pathbench.cli.folders import status as status_command
from pathbench.cli.folders import waiting
from pathbench.cli.help import HelpedTyper
from pathbench.cli.render import (
    RichProgress,
    TuningLines,
    console,
    evaluations_table,
    fmt,
    is_study,
    new_table,
    print_summary,
    say,
    show,
    show_grid,
    show_study,
    tuned_table,
)
from pathbench.cli.vehicle import vehicle_app
from pathbench.core.errors import (
    ConfigError,
    MachineError,
    PathbenchError,
    PathbenchWarning,
    is_machine_fault,
)

_STATE = {"debug": False}


class _App(HelpedTyper):
    """Typer app that renders pathbench errors as one line with exit code 2."""

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        debug = "--debug" in sys.argv[1:]
        warnings.showwarning = _one_line_warning
        try:
            return super().__call__(*args, **kwargs)
        except PathbenchError as exc:
            if debug or _STATE["debug"]:
                traceback.print_exc()
            sys.stderr.write(f"pathbench: error: {exc}\n")
            sys.exit(exc.exit_code)
        except OSError as exc:  # the machine's (a full disk) in any command: one line
            if not is_machine_fault(exc):
                raise
            if debug or _STATE["debug"]:
                traceback.print_exc()
            sys.stderr.write(f"pathbench: error: {MachineError(exc)}\n")
            sys.exit(MachineError.exit_code)


def _one_line_warning(message: Any, category: type[Warning], *args: Any, **kw: Any) -> None:
    """A pathbench notice as one line on stderr (others as Python prints them)."""
    if issubclass(category, PathbenchWarning):
        sys.stderr.write(f"pathbench: warning: {message}\n")
    else:
        _SHOW(message, category, *args, **kw)


_SHOW = warnings.showwarning

app = _App(
    name="pathbench",
    help="Benchmark path-tracking controllers for Ackermann-steered vehicles.",
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    # plain click help: rich markup would eat the units in brackets ("[km/h]")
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


# ------------------------------------------------------------------ one run
app.command()(cli_runs.simulate)
app.command()(cli_runs.score)


# ------------------------------------------------------------------ campaigns
@app.command()
def run(
    campaign: FsPath = typer.Argument(
        ..., metavar="CAMPAIGN", help="Campaign YAML file or built-in campaign name."
    ),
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
    wait: bool = typer.Option(
        False, "--wait", help="If another run writes the folder, wait for it (default: refuse)."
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
            wait=wait,
            on_wait=waiting(target),
        )
    except KeyboardInterrupt:
        sys.stderr.write("pathbench: interrupted; finished jobs are saved, rerun to resume\n")
        raise typer.Exit(130) from None
    print_summary(summary, quiet)
    raise typer.Exit(summary.exit_code)


app.command(name="status")(status_command)


@app.command()
def validate(
    campaign: FsPath = typer.Argument(
        ..., metavar="CAMPAIGN", help="Campaign YAML file or built-in campaign name."
    ),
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
    results: FsPath = typer.Argument(
        ..., metavar="RESULTS", help="Results folder (with metrics.parquet)."
    ),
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
    campaign: FsPath = typer.Argument(
        ..., metavar="CAMPAIGN", help="Base campaign (courses, speeds, settings)."
    ),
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
    file: FsPath = typer.Argument(
        ..., metavar="FILE", help="Study YAML file (a campaign with a study section)."
    ),
    out: FsPath | None = typer.Option(None, "--out", "-o", help="Results folder."),
    jobs: int | None = typer.Option(None, "-j", "--jobs", help="Workers (default: all cores)."),
    executor: str = typer.Option("process", "--executor", help="serial, process or dask."),
    address: str | None = typer.Option(None, "--address", help="Dask scheduler address."),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="No progress bar."),
    wait: bool = typer.Option(
        False, "--wait", help="If another run writes the folder, wait for it (default: refuse)."
    ),
) -> None:
    """Tune every tracker alike, then test the tuned gains.

    Tunes each tracker with the same budget on the training set (every replicate's seed),
    then runs the tuned gains on held-out courses and speeds, nominal and perturbed, with
    every replicate's gains and under each of the study's conditions (resumable).
    """
    from pathbench.studies.study import load_study
    from pathbench.studies.study_run import run_study

    st = load_study(file)
    if jobs is not None and jobs < 1:
        raise ConfigError(f"must be >= 1, got {jobs}", key="-j")
    target = out or FsPath("results") / st.name
    stage = (lambda _m: None) if quiet else say
    reps = st.tuning.replicates
    stage(
        f"study {st.name}: {len(st.trackers)} trackers, each tuned with "
        f"{st.tuning.budget} evaluations"
        + (f" × {reps} replicates" if reps > 1 else "")
        + f" → {target}"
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
            wait=wait,
            on_wait=waiting(target),
        )
    except KeyboardInterrupt:
        sys.stderr.write("pathbench: interrupted; finished runs are saved, rerun to resume\n")
        raise typer.Exit(130) from None
    show(tuned_table(res.tuned, st.tuning.budget))
    more = (["replicates/"] if reps > 1 else []) + [f"conditions/{c.slug}/" for c in st.conditions]
    console.print(
        f"study took {res.wall_s:.1f} s; wrote {target}/study.json, "
        f"{target}/tune.parquet, {target}/metrics.parquet"
        + (f" and the folders {', '.join(more)}" if more else ""),
        markup=False,
    )
    raise typer.Exit(res.evaluation.exit_code if res.evaluation else 0)


app.command()(cli_evaluate.evaluate)
app.command()(cli_speed.identify)
app.command()(cli_speed.match)
app.command()(cli_analyze.analyze)
app.command()(cli_init.init)
app.command()(cli_init.numerics)

# ------------------------------------------------------------------ list
app.command("list")(cli_init.list_)


app.command()(cli_runs.demo)
