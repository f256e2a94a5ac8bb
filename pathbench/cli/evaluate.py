"""``pathbench evaluate``: a plugin file to a score card against every built-in."""

from __future__ import annotations

import sys
import time
from pathlib import Path as FsPath

import typer

from pathbench.cli.folders import waiting
from pathbench.cli.render import RichProgress, TuningLines, say
from pathbench.core.errors import ConfigError


def evaluate(
    plugin: FsPath = typer.Argument(
        ..., metavar="PLUGIN", help="Python file that registers your tracker."
    ),
    tracker: str | None = typer.Option(
        None, "--tracker", help="Which tracker of the file (when it registers several)."
    ),
    suite: str = typer.Option(
        "standard",
        "--suite",
        help="Suite: standard, quick, a version (standard-v1) or a study file.",
    ),
    budget: int | None = typer.Option(
        None,
        "--budget",
        help="Tuning budget for every tracker (a derived suite: the built-ins are tuned "
        "again with it).",
    ),
    out: FsPath | None = typer.Option(
        None, "--out", "-o", help="Folder of the card and your tracker's study."
    ),
    cache: FsPath | None = typer.Option(
        None, "--cache", help="Folder of the built-ins' results (default: your pathbench cache)."
    ),
    jobs: int | None = typer.Option(None, "-j", "--jobs", help="Workers (default: all cores)."),
    executor: str = typer.Option("process", "--executor", help="serial, process or dask."),
    address: str | None = typer.Option(None, "--address", help="Dask scheduler address."),
    rerun_failed: bool = typer.Option(
        False, "--rerun-failed", help="Run failed jobs again (the built-ins' in the cache too)."
    ),
    force: bool = typer.Option(
        False, "--force", help="Use an --out folder that holds other results (replacing them)."
    ),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="Only the summary line."),
) -> None:
    """Score your tracker against every built-in, by a suite's protocol.

    Tunes the tracker with the suite's optimiser, budget and replicates, runs its held-out
    test under every condition of the suite, and ranks it in every cell against the
    suite's built-in trackers (their results cached per suite and code, computed on first
    use). Writes scorecard.md, scorecard.html and scorecard.json; prints one line.
    """
    from pathbench.studies.evaluate import claim_out, plugin_tracker
    from pathbench.studies.evaluate import evaluate as run_evaluation
    from pathbench.studies.suites import load_suite

    if jobs is not None and jobs < 1:
        raise ConfigError(f"must be >= 1, got {jobs}", key="-j")
    if budget is not None and budget < 1:
        raise ConfigError(f"must be >= 1, got {budget}", key="--budget")
    t0 = time.perf_counter()
    st = load_suite(suite, budget)
    plug = plugin_tracker(plugin, tracker, st)
    target = out or FsPath("results") / "evaluate" / plug.tracker
    claim_out(target, plug, st, force, cache)
    stage = (lambda _m: None) if quiet else say
    _budget_note(st)
    stage(f"evaluate {plug.tracker} ({plug.file}) on suite {st.version} → {target}")
    try:
        ev = run_evaluation(
            plug,
            st,
            target,
            on_stage=stage,
            cache=cache,
            study_kwargs={
                "progress": None if quiet else RichProgress(False),
                "on_generation": None if quiet else TuningLines(),
                "on_wait": waiting,
            },
            executor=executor,
            workers=jobs,
            address=address,
            rerun_failed=rerun_failed,
        )
    except KeyboardInterrupt:
        sys.stderr.write("pathbench: interrupted; finished runs are saved, rerun to resume\n")
        raise typer.Exit(130) from None
    _card(ev, stage, time.perf_counter() - t0)
    raise typer.Exit(ev.exit_code)


def _card(ev, stage, wall: float) -> None:
    """Write the card, say what it cost, print its summary line."""
    from pathbench.report.scorecard import write_card
    from pathbench.studies.scorecard import score_card

    card = score_card(ev)
    files = write_card(card, ev.out)
    built = "reused" if ev.reused else f"computed in {ev.stages['built-ins']:.0f} s"
    stage(
        f"built-ins {built}; {ev.plugin.tracker} tuned and tested in "
        f"{ev.stages['plugin']:.0f} s; {wall:.0f} s in all; wrote "
        + ", ".join(str(f) for f in files[:3])
    )
    say(card.summary())


def _budget_note(suite) -> None:
    """Say so when the budget is the initial population alone (no optimisation)."""
    tuning = suite.study.tuning
    if tuning.generations == 0:
        say(
            f"note: a budget of {tuning.budget} is the initial population alone "
            f"({tuning.population} points): no generation improves on it"
        )
