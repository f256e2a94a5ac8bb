"""What the command line prints: tables, numbers, and campaign progress (a live bar on
a terminal, plain complete lines in a log)."""

from __future__ import annotations

import math
from typing import Any

from rich.console import Console
from rich.table import Table

from pathbench.errors import ConfigError

console = Console(soft_wrap=True)  # long lines stay whole in logs (no hard wrapping)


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
    from pathbench.metrics import METRICS

    tbl = new_table(title, "metric", "value", "unit")
    for name, value in metrics.items():
        tbl.add_row(name, fmt(value), METRICS.get(name).unit if name in METRICS else "")
    return tbl


class RichProgress:
    """Progress of a campaign: a live bar on a terminal; otherwise (a log file, CI) a plain,
    complete line every few seconds and at every tenth of the jobs."""

    #: seconds between plain progress lines
    EVERY_S = 5.0

    def __init__(self, quiet: bool) -> None:
        self.quiet = quiet
        self._bar: Any = None
        self._task: Any = None
        self._n = 0
        self._t0 = 0.0
        self._last = 0.0
        self._done = 0
        self._tenth = 0
        self.total = 0

    def start(self, total: int, skipped: int) -> None:
        import time

        self._t0 = self._last = time.perf_counter()
        self.total = total
        self._done = skipped
        self._tenth = 10 * skipped // max(total, 1)
        if skipped:
            console.print(f"{skipped} of {total} jobs already done: resuming")
        if self.quiet or not console.is_terminal:
            return
        from rich.progress import (
            BarColumn,
            MofNCompleteColumn,
            Progress,
            TextColumn,
            TimeElapsedColumn,
            TimeRemainingColumn,
        )

        self._bar = Progress(
            TextColumn("[bold]running"),
            BarColumn(),
            MofNCompleteColumn(),
            TextColumn("{task.fields[counts]}"),
            TextColumn("{task.fields[rate]}"),
            TimeElapsedColumn(),
            TextColumn("eta"),
            TimeRemainingColumn(),
            console=console,
            transient=False,
        )
        self._bar.start()
        self._task = self._bar.add_task("jobs", total=total, completed=skipped, counts="", rate="")

    @staticmethod
    def _counts(counts: Any) -> str:
        return (
            f"ok {counts.get('ok', 0)} · diverged {counts.get('diverged', 0)} · "
            f"timeout {counts.get('timeout', 0)} · failed {counts.get('failed', 0)}"
        )

    def update(self, record: dict[str, Any], counts: Any) -> None:
        import time

        self._n += 1
        self._done += 1
        now = time.perf_counter()
        el = max(now - self._t0, 1e-9)
        rate = self._n / el
        if self._bar is not None:
            self._bar.update(
                self._task, advance=1, counts=self._counts(counts), rate=f"{rate:.1f} jobs/s"
            )
            return
        if self.quiet:
            return
        tenth = 10 * self._done // max(self.total, 1)
        if now - self._last < self.EVERY_S and tenth == self._tenth:
            return
        self._last, self._tenth = now, tenth
        left = self.total - self._done
        eta = f"eta {left / rate:.0f} s" if left else "done"
        pct = 100 * self._done / max(self.total, 1)
        console.print(
            f"running: {self._done}/{self.total} jobs ({pct:.0f} %) · {self._counts(counts)} · "
            f"{rate:.1f} jobs/s · {el:.0f} s elapsed · {eta}",
            markup=False,
            highlight=False,
            soft_wrap=True,
        )

    def finish(self) -> None:
        if self._bar is not None:
            self._bar.stop()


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
        console.print(f"  … and {len(summary.failures) - 10} more (see jobs/*.json)")
    if summary.stale:
        console.print(f"{summary.stale} records of jobs not in this campaign were left out")
    if summary.traces and not quiet_traces(summary):
        console.print(f"traces kept: {summary.traces}")
    if getattr(summary, "moved", 0):
        console.print(f"{summary.moved} records of the earlier layout (jobs/<id>.json) were "
                      "moved into records/ (Parquet parts)")  # fmt: skip
    if summary.outdated:
        console.print(f"{summary.outdated} records made by other code (another pathbench "
                      "version or a changed source) were run again")  # fmt: skip


def tuned_table(tuned: dict[str, Any], budget: int) -> Table:
    """Each tracker's tuned gains, J and the gains at a bound."""
    tbl = new_table(f"tuned gains (budget {budget} evaluations each, objective J)",
                    "tracker", "evaluations", "gains", "J", "at a bound")  # fmt: skip
    for trk, r in tuned.items():
        gains = ", ".join(f"{k}={v:g}" for k, v in r.best.gains.items())
        bound = ", ".join(f"{k} ({v})" for k, v in r.at_bound.items()) or "-"
        tbl.add_row(trk, str(len(r.evaluations)), gains, f"{r.best.objective:.3f}", bound)
    return tbl


def evaluations_table(res: Any, n: int = 5) -> Table:
    """The ``n`` best evaluations of one tuning."""
    tbl = new_table(f"{res.tracker}: {len(res.evaluations)} evaluations (objective J)",
                    "evaluation", *[b.name for b in res.bounds], "J", "runs lost")  # fmt: skip
    for e in sorted(res.evaluations, key=lambda e: (e.objective, e.index))[:n]:
        tbl.add_row(str(e.index), *[f"{e.gains[b.name]:g}" for b in res.bounds],
                    f"{e.objective:.3f}", str(e.failed))  # fmt: skip
    return tbl


def is_study(path: Any) -> bool:
    """Whether the YAML file ``path`` (or built-in campaign) is a study (has a ``study``
    section)."""
    from pathbench import yamlio
    from pathbench.campaign_files import campaign_file

    try:
        raw = yamlio.load(campaign_file(path))
    except ConfigError:
        return False  # load_campaign reports the file's problem
    return isinstance(raw, dict) and "study" in raw


def show_study(path: Any) -> None:
    """``pathbench validate`` of a study: trackers, ranges, runs per stage."""
    from pathbench.study import evaluation_campaign, load_study

    st = load_study(path)
    train = st.campaign(st.train)
    ev = evaluation_campaign(st, {t: {} for t in st.trackers})
    tbl = new_table(f"study {st.name}: {len(st.trackers)} trackers, {st.tuning.budget} "
                    "evaluations each", "tracker", "tuned gains (ranges)", "training runs",
                    "tuning runs")  # fmt: skip
    from pathbench.campaign import contestant
    from pathbench.optimise import bounds_of

    for t in st.trackers:
        mine = [j for j in train.jobs if contestant(j) == t]
        n = len(mine)
        ranges = ", ".join(f"{b.name} {b.low:g}–{b.high:g}"
                           for b in bounds_of(mine[0].spec["tracker"]["name"]))  # fmt: skip
        tbl.add_row(t, ranges, str(n), str(n * st.tuning.budget))
    show(tbl)
    console.print(f"then {len(ev)} evaluation runs: train and test × starts "
                  f"({', '.join(st.starts)}) × plant variants "
                  f"({', '.join(n for n, _ in st.variants)})", markup=False)  # fmt: skip
