"""Running a campaign into a results folder: what to run (``--only``, resume,
``--rerun-failed``), in which order, on which executor (:mod:`pathbench.execution.executors`),
and every record written atomically the moment it arrives, so an interrupted run
loses nothing and a rerun runs only what is missing."""

from __future__ import annotations

import contextlib
import os
import time
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

from pathbench.campaign.job import Job, Outcome, prepare
from pathbench.campaign.joblist import job_ids
from pathbench.campaign.schema import Campaign
from pathbench.campaign.trace_policy import TracePolicy
from pathbench.core.errors import ConfigError, MachineError, is_machine_fault
from pathbench.execution.dask import dask_client, run_dask
from pathbench.execution.executors import EXECUTORS, run_serial
from pathbench.execution.pool import ProcessPool, chunk_size
from pathbench.execution.selection import (
    check_only,
    estimated_cost,
    is_failure,
    lost_traces,
    matches,
    parse_only,
    stale_count,
    status_counts_of,
    to_run,
)
from pathbench.results.files import write_text
from pathbench.results.records import Record
from pathbench.results.store import ResultsDir, now_iso, run_digest

__all__ = [
    "EXECUTORS",
    "ProcessPool",
    "RunSummary",
    "dask_client",
    "parse_only",
    "run_campaign",
    "run_dask",
    "run_serial",
]


# --------------------------------------------------------------------------- campaign
class Progress(Protocol):
    """What :func:`run_campaign` reports to (the CLI renders it): ``start`` before anything
    runs (``total`` jobs, ``skipped`` of them already done, to run on ``workers`` processes
    of ``executor``), ``update`` as each job finishes, ``finish`` at the end."""

    def start(self, total: int, skipped: int, workers: int, executor: str) -> None: ...
    def update(self, record: Record, counts: Counter[str]) -> None: ...
    def finish(self) -> None: ...


@dataclass
class RunSummary:
    """What a run did."""

    out: Path
    total: int
    skipped: int
    ran: int
    counts: Counter[str] = field(default_factory=Counter)
    wall_s: float = 0.0
    failures: list[tuple[str, str]] = field(default_factory=list)
    stale: int = 0
    #: records of this campaign's jobs that other code made, run again
    outdated: int = 0
    #: which traces were kept (the policy, in words)
    traces: str = ""
    #: records of the earlier layout (jobs/<id>.json) moved into a part by this run
    moved: int = 0
    #: time this process spent writing outcomes (traces it received, records) [s]
    write_s: float = 0.0

    @property
    def exit_code(self) -> int:
        """0 if every job ran (diverged is a result), 3 if any failed or hit its wall limit."""
        return 3 if self.failures else 0


def run_campaign(
    campaign: Campaign,
    out: str | os.PathLike[str] | None = None,
    *,
    executor: str = "process",
    workers: int | None = None,
    address: str | None = None,
    only: dict[str, list[str]] | None = None,
    rerun_failed: bool = False,
    force: bool = False,
    job_timeout_s: float | None = None,
    progress: Progress | None = None,
    keep_traces: bool = True,
    traces: TracePolicy | None = None,
    pool: ProcessPool | None = None,
    wait: bool = False,
    on_wait: Callable[[dict[str, Any]], None] | None = None,
) -> RunSummary:
    """Run a campaign into a results folder, resuming what is already there.

    Parameters
    ----------
    campaign
        The loaded campaign.
    out
        Results folder (default ``results/<campaign name>``).
    executor
        ``serial``, ``process`` or ``dask``.
    pool
        With ``process``: a running :class:`~pathbench.execution.pool.ProcessPool` to use
        (and leave running) instead of starting one for this run — a study's or a
        tuning's many short runs share one (its workers must have the campaign's plugins).
    workers
        Worker processes (default: all cores).
    address
        Dask scheduler address (``tcp://host:8786``); a local cluster if None.
    only
        Run only jobs whose axes match (``{"tracker": ["stanley"]}``).
    rerun_failed
        Run again jobs whose record says ``failed`` or wall-clock ``timeout``.
    force
        Run into a folder that holds a different campaign (records whose ids
        still belong to this campaign are kept).
    job_timeout_s
        Wall-clock limit of one job (default: the campaign's ``job_timeout_s``).
    progress
        Progress reporter.
    keep_traces
        False: no traces at all (records only, e.g. for tuning evaluations), whatever the
        policy.
    traces
        The trace policy (default: the campaign's ``traces:``;
        :mod:`pathbench.campaign.trace_policy`).
        Metrics do not depend on it.
    wait
        If another live run writes the folder: wait for it to end, instead of refusing
        (:mod:`pathbench.results.lock`); ``on_wait`` is told who it is, once.

    Returns
    -------
    RunSummary
        Jobs run and skipped, their statuses, the failures.

    Raises
    ------
    ConfigError
        Unknown executor, ``--only`` axis, a folder holding another campaign, one this
        process cannot write, or one another run writes (``FolderBusy``).
    MachineError
        The machine stopped the run (a full disk: no job is blamed for it); what was
        saved stays, and the same call resumes.

    Examples
    --------
    Two Stanley gains on the lane change, in this process; a second run resumes and runs
    nothing:

    >>> import tempfile, pandas as pd
    >>> from pathbench.campaign.schema import loads_campaign
    >>> from pathbench.execution.runner import run_campaign
    >>> camp = loads_campaign("courses: [lane_change]\\nspeeds_kmh: [20]\\n"
    ...                       "trackers: {stanley: {k: [1, 4]}}\\n")
    >>> out = tempfile.mkdtemp()
    >>> s = run_campaign(camp, out, executor="serial")
    >>> s.ran, dict(s.counts), s.exit_code
    (2, {'ok': 2}, 0)
    >>> run_campaign(camp, out, executor="serial").skipped
    2
    >>> df = pd.read_parquet(f"{out}/metrics.parquet")
    >>> df["tracker.k"].tolist(), df["status"].tolist(), bool(df["rms_cte"].lt(0.01).all())
    ([1.0, 4.0], ['ok', 'ok'], True)
    """
    _check_executor(executor)
    only = only or {}
    check_only(campaign, only)
    res = ResultsDir(out or Path("results") / campaign.name)
    with res.writing(wait=wait, on_wait=on_wait):
        try:
            moved = _open_folder(res, campaign, force)
            all_jobs = campaign.jobs  # built one at a time when needed (a JobList)
            all_ids = job_ids(all_jobs)
            selected = [j for j in all_jobs if matches(j, only)] if only else all_jobs
            policy = TracePolicy("none") if not keep_traces else (traces or campaign.traces)
            keep = policy.keep(all_ids)
            states = res.states()
            res.code = run_digest(campaign.plugins)
            lost = lost_traces(res, states, keep)
            todo, outdated = to_run(states, selected, rerun_failed, lost, res.code)
            summary = RunSummary(res.root, len(selected), len(selected) - len(todo), len(todo))
            summary.outdated, summary.moved = outdated, moved
            summary.stale = stale_count(states, set(all_ids))
            summary.traces = policy.describe(len(all_jobs))
            n_workers = max(1, workers or os.cpu_count() or 1)
            info = _info(
                campaign, policy.to_plain() if keep_traces else "none", executor, n_workers
            )
            res.write_manifest({**info, "finished": None, "state": "running"})
            todo_ids = set(job_ids(todo))
            done = status_counts_of(states, [j for j in job_ids(selected) if j not in todo_ids])
            del states, todo_ids
            on_result = _Recorder(res, summary, done, progress)
            if progress:
                n_pool = 1 if executor == "serial" else max(1, min(n_workers, len(todo)))
                progress.start(len(selected), summary.skipped, n_pool, executor)
            t0 = time.perf_counter()
            state, fault = "finished", None
            try:
                timeout = float(job_timeout_s or campaign.job_timeout_s)
                args = (timeout, n_workers, address, campaign, keep, str(res.traces_dir), pool)
                fault = _dispatch_guarded(executor, todo, on_result, *args)
                state = "stopped by a fault of the machine" if fault else state
            except KeyboardInterrupt:
                state = "interrupted"
                raise
            except BaseException:
                state = "failed"
                raise
            finally:
                summary.wall_s = time.perf_counter() - t0
                if progress:
                    progress.finish()
                fault = _close_folder(
                    res, campaign, all_jobs, all_ids, info, state, summary.wall_s, fault
                )
            if fault is not None:
                raise _stopped(fault, res, all_ids)
        except OSError as exc:  # the machine's, before or after the jobs (the folder's files)
            if not is_machine_fault(exc):
                raise
            raise _stopped(MachineError(exc, HERE), res, job_ids(campaign.jobs)) from None
    return summary


#: where a fault of the machine met by the runner itself happened
HERE = "this process, writing the results"


def _info(campaign: Campaign, traces: Any, executor: str, n_workers: int) -> dict[str, Any]:
    """What the manifest says of a run from its start."""
    return {
        "campaign": campaign.name,
        "campaign_hash": campaign.campaign_hash,
        "traces": traces,
        "campaign_file": campaign.source,
        "jobs": len(campaign.jobs),
        "started": now_iso(),
        "executor": executor,
        "workers": n_workers if executor != "serial" else 1,
    }


def _dispatch_guarded(*args: Any) -> MachineError | None:
    """:func:`_dispatch`; a fault of the machine (in a worker or here, writing) is returned,
    not raised, so that what is saved is written before the run stops."""
    try:
        _dispatch(*args)
    except MachineError as exc:
        return exc
    except OSError as exc:
        if not is_machine_fault(exc):
            raise
        return MachineError(exc, HERE)
    return None


def _stopped(fault: MachineError, res: ResultsDir, all_ids: Sequence[str]) -> MachineError:
    """The run's one-line error: the machine's fault, and how many jobs are saved."""
    with contextlib.suppress(OSError):
        res.flush()
    try:  # the records on disk (those still in memory, unwritten, run again)
        on_disk = set(res.records.table(["id"]).column("id").to_pylist())
        what = f"{len(on_disk.intersection(all_ids))} of {len(all_ids)} jobs are saved"
    except OSError:
        what = "the jobs written so far are saved"
    return MachineError(
        fault.fault, fault.where, f"{what}; fix that, then run the same command to resume"
    )


def _check_executor(executor: str) -> None:
    """Raise a located error for an unknown executor name."""
    if executor not in EXECUTORS:
        from pathbench.core.registry import suggest

        raise ConfigError(
            f"unknown executor '{executor}'",
            key="--executor",
            hint=suggest(executor, list(EXECUTORS)),
        )


def _open_folder(res: ResultsDir, campaign: Campaign, force: bool) -> int:
    """Check and prepare the folder (earlier layouts moved, damaged traces set aside) and
    write the resolved campaign into it; returns the number of records moved."""
    _check_folder(res, campaign, force)
    moved = res.prepare()
    res.clean_temporaries()
    res.set_aside_damaged_traces()
    import yaml

    write_text(res.root / "campaign.yaml", yaml.safe_dump(campaign.resolved, sort_keys=False))
    return moved


def _close_folder(
    res: ResultsDir,
    campaign: Campaign,
    all_jobs: Sequence[Job],
    all_ids: Sequence[str],
    info: dict[str, Any],
    state: str,
    wall_s: float,
    fault: MachineError | None = None,
) -> MachineError | None:
    """Write metrics.parquet (the last records first) and the final manifest. A fault of
    the machine meanwhile is returned (the first one, if the run already met one); after
    an interruption or another error it is left unsaid, not raised over that one."""
    try:
        rows = res.write_metrics(all_jobs, campaign.units, axes=campaign.axes)
        res.write_manifest(
            {
                **info,
                "finished": now_iso(),
                "state": state,
                "wall_s": wall_s,
                "rows": rows,
                "counts": dict(res.status_counts(all_ids)),
                "missing": len(all_jobs) - rows,
            }
        )
    except OSError as exc:
        if not is_machine_fault(exc):
            raise
        if state in ("interrupted", "failed"):
            return fault
        return fault or MachineError(exc, HERE)
    return fault


@dataclass
class _Recorder:
    """Writes each outcome the moment it arrives, counts it and reports progress."""

    res: ResultsDir
    summary: RunSummary
    counts: Counter[str]
    progress: Progress | None

    def __call__(self, job: Job, outcome: Outcome) -> None:
        t0 = time.perf_counter()
        rec = self.res.write_outcome(job, outcome)
        self.summary.write_s += time.perf_counter() - t0
        self.counts[rec.status] += 1
        self.summary.counts[rec.status] += 1
        if is_failure(rec.status, rec.error):
            self.summary.failures.append((job.job_id, rec.reason))
        if self.progress:
            self.progress.update(rec, self.counts)


def _check_folder(res: ResultsDir, campaign: Campaign, force: bool) -> None:
    """Refuse a folder that holds another campaign (or another version's) unless forced."""
    old = res.manifest()
    if old is None or old.get("campaign_hash") == campaign.campaign_hash or force:
        return
    from pathbench import __version__

    if old.get("pathbench") not in (None, __version__):
        raise ConfigError(
            f"{res.root} holds results of pathbench {old.get('pathbench')} (this is "
            f"{__version__}; job ids include the version, so none would be reused)",
            hint="delete the folder, use --out for another, or --force to run into it",
        )
    raise ConfigError(
        f"{res.root} holds results of a different campaign "
        f"(hash {old.get('campaign_hash')} vs {campaign.campaign_hash})",
        hint="use --force to run into it (jobs whose ids still match are kept) "
        "or --out for another folder",
    )


def _dispatch(
    executor: str,
    todo: Sequence[Job],
    on_result: Any,
    timeout: float,
    n_workers: int,
    address: str | None,
    campaign: Campaign,
    keep: dict[str, str],
    trace_dir: str,
    pool: ProcessPool | None = None,
) -> None:
    """Run ``todo`` on the executor, handing each outcome to ``on_result`` (serial and
    process workers write the traces they keep into ``trace_dir``; Dask sends them back)."""
    if not todo:
        return
    if executor != "serial":
        prepare(todo)  # compile shared solvers once, here, before the workers start
    if executor == "serial":
        run_serial(
            todo,
            on_result,
            timeout=timeout,
            plugins=campaign.plugins,
            keep=keep,
            trace_dir=trace_dir,
        )
    elif executor == "process" and pool is not None and pool.plugins == list(campaign.plugins):
        pool.run(todo, on_result, timeout=timeout, keep=keep, trace_dir=trace_dir)
    elif executor == "process":
        with ProcessPool(min(n_workers, len(todo)), campaign.plugins) as own:
            own.run(todo, on_result, timeout=timeout, keep=keep, trace_dir=trace_dir)
    else:
        # chunks of about CHUNK_S of work, from the estimated job time (~1/500 of the
        # simulated time per unit of tracker cost: conservative, so chunks stay small)
        est = sum(estimated_cost(j) for j in todo) / len(todo) / 500.0
        with dask_client(address, n_workers) as client:
            run_dask(
                todo,
                on_result,
                timeout=timeout,
                client=client,
                plugins=campaign.plugins,
                keep=keep,
                chunk=chunk_size(est, len(todo), n_workers),
            )
