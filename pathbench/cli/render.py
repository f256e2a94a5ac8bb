"""What the command line prints: tables, numbers, and campaign progress (a live bar on
a terminal, plain complete lines in a log)."""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import IO, Any

from rich.console import Console
from rich.table import Table
from rich.text import Text

from pathbench.core.errors import ConfigError

#: the width of output that is not a terminal (a log, a pipe, CI): wide enough that no
#: table is ever wrapped (rich would wrap to 80 columns)
LOG_WIDTH = 10_000


def make_console(file: IO[str] | None = None) -> Console:
    """The console every command prints to (``file``: default standard output). Text is
    printed as written (``markup=False``: rich markup would take a unit in brackets,
    ``[km/h]`` or ``[s]``, for a style and drop it), long lines are never hard-wrapped, and
    without a terminal a table is printed at its full width, one line per row."""
    con = Console(file=file, soft_wrap=True, markup=False, emoji=False)
    if not con.is_terminal:
        con.width = LOG_WIDTH
    return con


console = make_console()


def say(line: str) -> None:
    """Print one line as it is (no markup, no highlighting)."""
    console.print(line, markup=False, highlight=False, soft_wrap=True)


def new_table(title: str, *columns: str) -> Table:
    """A table with these columns; numeric ones (``n``, ``value``) are right-aligned."""
    tbl = Table(title=title)
    for col in columns:
        tbl.add_column(col, justify="right" if col in ("n", "value") else "left")
    return tbl


def fmt(value: Any) -> str:
    if isinstance(value, float):
        if math.isnan(value):
            return "-"
        if value != 0 and (abs(value) >= 1e5 or abs(value) < 1e-3):
            return f"{value:.4g}"
        return f"{value:.4f}".rstrip("0").rstrip(".") if abs(value) < 1e4 else f"{value:.1f}"
    return str(value)


def show(tbl: Table) -> None:
    """Print a table with its title and caption as plain lines of their own.

    (rich wraps a title to the table's width, which cuts long titles mid-phrase.)
    """
    if tbl.title:
        console.print(str(tbl.title), markup=False, highlight=False, soft_wrap=True)
        tbl.title = None
    caption, tbl.caption = tbl.caption, None
    console.print(tbl)
    if caption:
        console.print(str(caption), markup=False, highlight=False, soft_wrap=True)


def metrics_table(title: str, metrics: dict[str, float]) -> Table:
    """One row per metric: name, value, unit (tracker statistics have none)."""
    from pathbench.sim.metrics import METRICS

    tbl = new_table(title, "metric", "value", "unit")
    for name, value in metrics.items():
        tbl.add_row(name, fmt(value), METRICS.get(name).unit if name in METRICS else "")
    return tbl


def duration(seconds: float) -> str:
    """A wall time a person reads at a glance: ``4.2 s``, ``42 s``, ``12 min``, ``1.5 h``."""
    if seconds < 10:
        return f"{seconds:.1f} s"
    if seconds < 100:
        return f"{seconds:.0f} s"
    if seconds < 6000:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.1f} h"


@dataclass
class Pace:
    """The pace of a run: jobs per second counted from the first job to finish, so that
    neither the workers' start-up nor the first jobs' own time (the longest jobs go first)
    makes it absurd; ``None`` until it means something — ``2 × workers`` jobs (at least 3)
    finished after the first one, over at least ``min_s`` seconds."""

    workers: int = 1
    min_s: float = 2.0
    first: float | None = None
    since_first: int = 0
    last: float = 0.0

    def tick(self, now: float) -> None:
        """A job finished at ``now``."""
        if self.first is None:
            self.first = now
        else:
            self.since_first += 1
        self.last = now

    @property
    def rate(self) -> float | None:
        """Jobs per second since the first one finished, or None while too few have."""
        if self.first is None or self.since_first < max(3, 2 * self.workers):
            return None
        span = self.last - self.first
        return self.since_first / span if span >= self.min_s else None

    def eta(self, left: int) -> float | None:
        """Seconds until ``left`` more jobs are done at this pace (None: not known yet)."""
        rate = self.rate
        return None if rate is None else left / rate


def done_text(total: int, skipped: int, reused: tuple[int, str] | None = None) -> str:
    """What a run says first about the jobs it will not run (empty if none)."""
    n_reused, source = reused if reused else (0, "")
    n_reused = min(n_reused, skipped)
    if skipped == total and total and not n_reused:
        return f"all {total} jobs already done: nothing to run"
    parts = [f"{n_reused} jobs reused from {source}"] if n_reused else []
    if skipped > n_reused:
        more = "more " if n_reused else ""
        parts.append(f"{skipped - n_reused} {more}of {total} jobs already done: resuming")
    return "; ".join(parts)


def starting_text(left: int, workers: int, executor: str) -> str:
    """What a run says the moment it starts (before its workers are up)."""
    if executor == "serial":
        return f"running {left} jobs in this process"
    if executor == "dask":
        return f"sending {left} jobs to Dask ({workers} workers)"
    return f"starting {workers} worker{'s' if workers != 1 else ''} for {left} jobs"


class RichProgress:
    """Progress of a campaign: a live bar on a terminal; otherwise (a log file, CI) a plain,
    complete line every few seconds and at every tenth of the jobs. Either says at once what
    it starts, and gives a rate and an ETA only once they mean something (:class:`Pace`)."""

    #: seconds between plain progress lines
    EVERY_S = 5.0

    def __init__(self, quiet: bool, clock: Callable[[], float] = time.perf_counter) -> None:
        self.quiet = quiet
        self.clock = clock
        self.pace = Pace()
        self._bar: Any = None
        self._task: Any = None
        self._t0 = 0.0
        self._last = 0.0
        self._done = 0
        self._tenth = 0
        self._reused: tuple[int, str] | None = None
        self.total = 0

    def reused(self, n: int, source: str) -> None:
        """``n`` of the jobs already done were taken from ``source`` (said at the start)."""
        self._reused = (n, source)

    def start(self, total: int, skipped: int, workers: int = 1, executor: str = "process") -> None:
        """Say what is done and what starts (the done jobs even when quiet)."""
        self._t0 = self._last = self.clock()
        self.total = total
        self._done = skipped
        self._tenth = 10 * skipped // max(total, 1)
        self.pace = Pace(workers)
        said = done_text(total, skipped, self._reused)
        if said:
            say(said)
        left = total - skipped
        if self.quiet or not left:
            return
        say(starting_text(left, workers, executor))
        if console.is_terminal:
            self._start_bar(total, skipped)

    def _start_bar(self, total: int, skipped: int) -> None:
        from rich.progress import (
            BarColumn,
            MofNCompleteColumn,
            Progress,
            TextColumn,
            TimeElapsedColumn,
        )

        self._bar = Progress(
            TextColumn("{task.fields[phase]}", style="bold", markup=False),
            BarColumn(bar_width=20),
            MofNCompleteColumn(),
            TextColumn("{task.fields[counts]}", markup=False),
            TimeElapsedColumn(),
            TextColumn("{task.fields[pace]}", markup=False),
            console=console,
            transient=False,
        )
        self._bar.start()
        self._task = self._bar.add_task(
            "jobs", total=total, completed=skipped, counts="", pace="", phase="starting"
        )

    @staticmethod
    def _counts(counts: Any, short: bool = False) -> str:
        """Jobs by status; ``short`` (the bar, which must fit a terminal's line): the ones
        that are not ok only where there are any."""
        shown = [(k, counts.get(k, 0)) for k in ("ok", "diverged", "timeout", "failed")]
        return " · ".join(f"{k} {n}" for k, n in shown if n or k == "ok" or not short)

    def _pace_text(self) -> str:
        """``6.9 jobs/s · eta 4 s`` once the pace is known; ``done`` at the end."""
        left = self.total - self._done
        rate = self.pace.rate
        parts = [f"{rate:.1f} jobs/s"] if rate is not None else []
        if not left:
            parts.append("done")
        elif rate is not None:
            parts.append(f"eta {duration(left / rate)}")
        return " · ".join(parts)

    def update(self, record: Any, counts: Any) -> None:
        """A job finished."""
        now = self.clock()
        self._done += 1
        self.pace.tick(now)
        if self._bar is not None:
            self._bar.update(
                self._task,
                advance=1,
                counts=self._counts(counts, short=True),
                pace=self._pace_text(),
                phase="running",
            )
            return
        if self.quiet:
            return
        tenth = 10 * self._done // max(self.total, 1)
        if now - self._last < self.EVERY_S and tenth == self._tenth:
            return
        self._last, self._tenth = now, tenth
        pct = 100 * self._done / max(self.total, 1)
        parts = [
            f"running: {self._done}/{self.total} jobs ({pct:.0f} %)",
            self._counts(counts),
            f"{duration(now - self._t0)} elapsed",
            self._pace_text(),
        ]
        say(" · ".join(p for p in parts if p))

    def finish(self) -> None:
        """Stop the bar."""
        if self._bar is not None:
            self._bar.stop()


class TuningLines:
    """One line per generation of a tuning (:class:`~pathbench.studies.optimiser.Generation`):
    evaluations done of the budget, the best J so far, the elapsed time and, from the second
    generation on, an ETA from the pace of the generations after the first (whose time
    holds the start-up)."""

    def __init__(self, out: Callable[[str], None] = say) -> None:
        self.out = out
        self._first: dict[str, tuple[int, float]] = {}

    def __call__(self, g: Any) -> None:
        n0, t0 = self._first.setdefault(g.tracker, (g.evaluations, g.elapsed_s))
        parts = [
            f"  {g.tracker}: {g.evaluations}/{g.budget} evaluations (generation "
            f"{g.index + 1} of {g.generations + 1})",
            f"best J {g.best:.3f}",
            f"{duration(g.elapsed_s)} elapsed",
        ]
        left = g.budget - g.evaluations
        if left <= 0:
            parts.append("done")
        elif g.evaluations > n0 and g.elapsed_s > t0:
            rate = (g.evaluations - n0) / (g.elapsed_s - t0)
            parts.append(f"eta {duration(left / rate)}")
        self.out(" · ".join(parts))


def quiet_traces(summary: Any) -> bool:
    """The default of keeping every trace goes unsaid."""
    return summary.traces.startswith("every trace")


def print_summary(summary: Any, quiet: bool) -> None:
    tbl = Table(title=f"{summary.out}: {summary.ran} run, {summary.skipped} already done")
    for col in ("status", "jobs (this run)"):
        tbl.add_column(col)
    for status in ("ok", "diverged", "timeout", "failed"):
        tbl.add_row(status, str(summary.counts.get(status, 0)))
    rate = summary.ran / summary.wall_s if summary.wall_s > 0 else 0.0
    tbl.caption = f"wall time {summary.wall_s:.2f} s ({rate:.1f} jobs/s)"
    show(tbl)
    for jid, reason in summary.failures[:10]:
        console.print(f"  {jid}: {reason}", markup=False, highlight=False)
    if len(summary.failures) > 10:
        say(
            f"  and {len(summary.failures) - 10} more (metrics.parquet has every job's "
            "status and error)"
        )
    if summary.stale:
        console.print(f"{summary.stale} records of jobs not in this campaign were left out")
    if summary.traces and not quiet_traces(summary):
        console.print(f"traces kept: {summary.traces}")
    if getattr(summary, "moved", 0):
        console.print(
            f"{summary.moved} records of the earlier layout (jobs/<id>.json) were "
            "moved into records/ (Parquet parts)"
        )
    if summary.outdated:
        console.print(
            f"{summary.outdated} records made by other code (another pathbench "
            "version or a changed source) were run again"
        )


def show_grid(sel: Any, tracker: str, groups: list[str], objective: str) -> None:
    """``pathbench tune --sweep``: the best gains per cell, the robust choice over the cells
    and the refinement (:class:`pathbench.studies.grid.Selection`)."""
    tbl = Table(
        title=f"best {', '.join(sel.gains)} of {tracker} per {' × '.join(groups)} "
        f"(objective {objective})"
    )
    multi = bool(len(sel.best)) and bool((sel.best["cells"] > 1).any())
    shown = f"mean {objective}" if multi else objective
    for col in [*groups, *sel.gains, shown, *(["worst / cell best", "cells"] if multi else [])]:
        tbl.add_column(col)
    for _, row in sel.best.iterrows():
        cells = [fmt(row[c]) for c in groups] + [fmt(row[f"tracker.{g}"]) for g in sel.gains]
        extra = [fmt(row["worst_normalised"]), str(int(row["cells"]))] if multi else []
        tbl.add_row(*cells, fmt(row["objective"]), *extra)
    show(tbl)
    if sel.robust is None:
        console.print(f"No robust choice: {sel.message}", style="bold red")
    else:
        chosen = ", ".join(f"{k}={v:g}" for k, v in sel.robust.items())
        console.print(
            f"robust choice (smallest worst objective / cell best = "
            f"{sel.robust_worst:.3f} over {' × '.join(sel.cells)}): {chosen}",
            markup=False,
            highlight=False,
        )
        console.print(sel.margin_text(), markup=False, highlight=False)
    if sel.refined:
        r = sel.refined
        if "gains" in r:
            console.print(
                f"refined: {r['gains'] or 'no better point'}; worst normalised "
                f"{r['worst_normalised']:.4f} vs grid {r['grid_worst_normalised']:.4f} "
                f"({r['gain_pct']:.2f} % better, {r['evaluations']} evaluations)"
            )
        else:
            console.print(f"refine: {r.get('note')}")


def tuned_table(tuned: dict[str, Any], budget: int) -> Table:
    """Each tracker's tuned gains, J and the gains at a bound."""
    tbl = new_table(
        f"tuned gains (budget {budget} evaluations each, objective J)",
        "tracker",
        "evaluations",
        "gains",
        "J",
        "at a bound",
    )
    for trk, r in tuned.items():
        gains = ", ".join(f"{k}={v:g}" for k, v in r.best.gains.items())
        bound = ", ".join(f"{k} ({v})" for k, v in r.at_bound.items()) or "-"
        tbl.add_row(trk, str(len(r.evaluations)), gains, f"{r.best.objective:.3f}", bound)
    return tbl


def evaluations_table(res: Any, n: int = 5) -> Table:
    """The ``n`` best evaluations of one tuning."""
    tbl = new_table(
        f"{res.tracker}: {len(res.evaluations)} evaluations (objective J)",
        "evaluation",
        *[b.name for b in res.bounds],
        "J",
        "runs lost",
    )
    for e in sorted(res.evaluations, key=lambda e: (e.objective, e.index))[:n]:
        tbl.add_row(
            str(e.index),
            *[f"{e.gains[b.name]:g}" for b in res.bounds],
            f"{e.objective:.3f}",
            str(e.failed),
        )
    return tbl


def is_study(path: Any) -> bool:
    """Whether the YAML file ``path`` (or built-in campaign) is a study (has a ``study``
    section)."""
    from pathbench.campaign.files import campaign_file
    from pathbench.core import yamlio

    try:
        raw = yamlio.load(campaign_file(path))
    except ConfigError:
        return False  # load_campaign reports the file's problem
    return isinstance(raw, dict) and "study" in raw


def show_study(path: Any) -> None:
    """``pathbench validate`` of a study: trackers, ranges, runs per stage."""
    from pathbench.studies.study import load_study
    from pathbench.studies.study_run import evaluation_campaign

    st = load_study(path)
    train = st.campaign(st.train)
    ev = evaluation_campaign(st, {t: {} for t in st.trackers})
    tbl = new_table(
        f"study {st.name}: {len(st.trackers)} trackers, {st.tuning.budget} evaluations each"
        + (f" in each of {st.tuning.replicates} replicates" if st.tuning.replicates > 1 else ""),
        "tracker",
        "tuned gains (ranges)",
        "training runs",
        "tuning runs",
    )
    from pathbench.campaign.schema import contestant
    from pathbench.control.trackers import TRACKERS
    from pathbench.core.config import field_unit
    from pathbench.studies.optimiser import bounds_of

    for t in st.trackers:
        mine = [j for j in train.jobs if contestant(j) == t]
        n = len(mine)
        name = mine[0].spec["tracker"]["name"]
        params = TRACKERS.get(name).Params
        ranges = ", ".join(
            f"{b.name} {b.low:g}–{b.high:g} {field_unit(params, b.name)}".rstrip()
            for b in bounds_of(name)
        )
        tbl.add_row(t, Text(ranges), str(n), str(n * st.tuning.budget * st.tuning.replicates))
    show(tbl)
    console.print(
        f"then {len(ev)} evaluation runs: train and test × starts "
        f"({', '.join(st.starts)}) × plant variants "
        f"({', '.join(n for n, _ in st.variants)})",
        markup=False,
    )
    from pathbench.studies.conditions import condition_campaign

    n_test = len(st.campaign(st.test)) if st.tuning.replicates > 1 else 0
    if n_test:
        console.print(
            f"then up to {n_test * st.tuning.replicates} held-out runs with every "
            "replicate's gains",
            markup=False,
        )
    for c in st.conditions:
        n_c = len(condition_campaign(st, c, {t: {} for t in st.trackers}))
        console.print(f"then {n_c} held-out runs under '{c.name}' ({c.kind})", markup=False)
