"""Running a campaign into a results folder: what to run (``--only``, resume,
``--rerun-failed``), in which order, on which executor (:mod:`pathbench.execution.executors`),
and every record written atomically the moment it arrives, so an interrupted run
loses nothing and a rerun runs only what is missing."""

from __future__ import annotations

import os
import time
from collections import Counter
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

from pathbench.campaign.job import Job, Outcome, prepare
from pathbench.campaign.joblist import Subset, job_ids
from pathbench.campaign.schema import Campaign
from pathbench.campaign.trace_policy import TracePolicy
from pathbench.core.errors import ConfigError
from pathbench.execution.dask import dask_client, run_dask
from pathbench.execution.executors import EXECUTORS, run_serial
from pathbench.execution.pool import ProcessPool, chunk_size
from pathbench.results.records import Record
from pathbench.results.store import ResultsDir, now_iso, write_text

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


def parse_only(items: Sequence[str] | None) -> dict[str, list[str]]:
    """``["tracker=stanley", "course=circle"]`` → ``{"tracker": ["stanley"], ...}``."""
    out: dict[str, list[str]] = {}
    for item in items or []:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise ConfigError(f"expected AXIS=VALUE, got {item!r}", key="--only")
        out.setdefault(key.strip(), []).append(value.strip())
    return out


def _value_matches(value: Any, want: str) -> bool:
    """An axis value matches ``--only`` text equal to it as text or as a number."""
    if value is None:
        return False
    if str(value) == want:
        return True
    try:
        return float(value) == float(want)
    except (TypeError, ValueError):
        return False


def _matches(job: Job, only: dict[str, list[str]]) -> bool:
    return all(
        any(_value_matches(job.axes.get(key), want) for want in values)
        for key, values in only.items()
    )


def check_only(campaign: Campaign, only: dict[str, list[str]]) -> None:
    """Refuse an ``--only`` axis the campaign lacks, or a value no job has on that axis.

    Raises
    ------
    ConfigError
        Naming the axis or value, with a did-you-mean from the campaign's axes or values.
    """
    from pathbench.core.registry import suggest

    for key, wanted in only.items():
        if key not in campaign.axes:
            raise ConfigError(
                f"no axis '{key}' in this campaign",
                key="--only",
                hint=suggest(key, list(campaign.axes)),
            )
        values = campaign.axes[key]
        for want in wanted:
            if not any(_value_matches(v, want) for v in values):
                raise ConfigError(
                    f"no job has {key}={want}",
                    key="--only",
                    hint=suggest(
                        want, [f"{v:g}" if isinstance(v, float) else str(v) for v in values]
                    ),
                )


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

    Returns
    -------
    RunSummary
        Jobs run and skipped, their statuses, the failures.

    Raises
    ------
    ConfigError
        Unknown executor, ``--only`` axis, or a folder holding another campaign.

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
    res, moved = _open_folder(campaign, out, force)
    all_jobs = campaign.jobs  # built one at a time when needed (a JobList)
    all_ids = job_ids(all_jobs)
    selected = [j for j in all_jobs if _matches(j, only)] if only else all_jobs
    states = res.states()
    todo, outdated = _to_run(states, selected, rerun_failed)
    summary = RunSummary(res.root, len(selected), len(selected) - len(todo), len(todo))
    summary.outdated, summary.moved = outdated, moved
    summary.stale = _stale(states, set(all_ids))
    n_workers = max(1, workers or os.cpu_count() or 1)
    info = {
        "campaign": campaign.name,
        "campaign_hash": campaign.campaign_hash,
        "traces": (traces or campaign.traces).to_plain() if keep_traces else "none",
        "campaign_file": campaign.source,
        "jobs": len(all_jobs),
        "started": now_iso(),
        "executor": executor,
        "workers": n_workers if executor != "serial" else 1,
    }
    res.write_manifest({**info, "finished": None, "state": "running"})
    todo_ids = set(job_ids(todo))
    done = _status_counts(states, [j for j in job_ids(selected) if j not in todo_ids])
    del states, todo_ids
    policy = TracePolicy("none") if not keep_traces else (traces or campaign.traces)
    keep = policy.keep(all_ids)
    summary.traces = policy.describe(len(all_jobs))
    on_result = _Recorder(res, summary, done, progress)
    if progress:
        n_pool = 1 if executor == "serial" else max(1, min(n_workers, len(todo)))
        progress.start(len(selected), summary.skipped, n_pool, executor)
    t0 = time.perf_counter()
    state = "finished"
    try:
        timeout = float(job_timeout_s or campaign.job_timeout_s)
        _dispatch(
            executor,
            todo,
            on_result,
            timeout,
            n_workers,
            address,
            campaign,
            keep,
            str(res.traces_dir),
            pool,
        )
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
        _close_folder(res, campaign, all_jobs, all_ids, info, state, summary.wall_s)
    return summary


def _check_executor(executor: str) -> None:
    """Raise a located error for an unknown executor name."""
    if executor not in EXECUTORS:
        from pathbench.core.registry import suggest

        raise ConfigError(
            f"unknown executor '{executor}'",
            key="--executor",
            hint=suggest(executor, list(EXECUTORS)),
        )


def _open_folder(
    campaign: Campaign, out: str | os.PathLike[str] | None, force: bool
) -> tuple[ResultsDir, int]:
    """The results folder, checked, prepared (earlier layouts moved) and holding the
    resolved campaign; with the number of records moved."""
    res = ResultsDir(out or Path("results") / campaign.name)
    _check_folder(res, campaign, force)
    moved = res.prepare()
    res.clean_temporaries()
    import yaml

    write_text(res.root / "campaign.yaml", yaml.safe_dump(campaign.resolved, sort_keys=False))
    return res, moved


def _close_folder(
    res: ResultsDir,
    campaign: Campaign,
    all_jobs: Sequence[Job],
    all_ids: Sequence[str],
    info: dict[str, Any],
    state: str,
    wall_s: float,
) -> None:
    """Write metrics.parquet (the last records first) and the final manifest."""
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
        if _is_failure(rec.status, rec.error):
            self.summary.failures.append((job.job_id, rec.reason))
        if self.progress:
            self.progress.update(rec, self.counts)


def _stale(states: dict[str, dict[str, Any]], ids: set[str]) -> int:
    """Records of jobs no longer in the campaign (scored external drives are kept)."""
    return sum(1 for jid, st in states.items() if jid not in ids and st.get("source") != "external")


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


def _to_run(
    states: dict[str, dict[str, Any]], selected: Sequence[Job], rerun_failed: bool
) -> tuple[Subset, int]:
    """The selected jobs without a record, with one that other code made (counted: the
    second value), or with a failed one if asked; longest first so that no long job is left
    for the end (a view of ``selected``: its jobs are built when they are sent)."""
    from pathbench.results.store import code_digest

    code = code_digest()
    todo: list[tuple[float, int]] = []
    outdated = 0
    for i, jid in enumerate(job_ids(selected)):
        st = states.get(jid)
        if st is not None:
            if st.get("code") != code:
                outdated += 1
            elif not rerun_failed or not _is_failure(st["status"], st.get("error")):
                continue
        todo.append((-estimated_cost(selected[i]), i))
    todo.sort()  # stable on ties: campaign order
    return Subset(selected, [i for _, i in todo]), outdated


def _status_counts(states: dict[str, dict[str, Any]], ids: Iterable[str]) -> Counter[str]:
    counts: Counter[str] = Counter()
    for jid in ids:
        st = states.get(jid)
        if st is not None:
            counts[st["status"]] += 1
    return counts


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


_LENGTHS: dict[str, float] = {}
_BY_ID: dict[int, tuple[Any, str]] = {}  # id of a course dict → (the dict, its JSON)


def estimated_cost(job: Job) -> float:
    """Rough wall time of a job (simulated time × tracker cost), for dispatch order only."""
    from pathbench.sim.runspec import canonical_json

    c = job.spec["course"]
    seen = _BY_ID.get(id(c))  # a course dict is shared by its jobs: no JSON for each
    if seen is not None and seen[0] is c:
        key = seen[1]
    else:
        key = canonical_json(c)
        if len(_BY_ID) >= 256:  # keeps no campaign's courses alive for long
            _BY_ID.clear()
        _BY_ID[id(c)] = (c, key)
    if key not in _LENGTHS:
        try:
            from pathbench.model.courses import build_course

            _LENGTHS[key] = build_course(c["kind"], c["params"]).length
        except Exception:  # a broken course fails in its job, not here
            _LENGTHS[key] = 100.0
    duration = job.spec["sim"].get("duration_s")
    t = duration if duration else _LENGTHS[key] / max(float(job.spec["speed_kmh"]) / 3.6, 0.5)
    from pathbench.control.trackers import TRACKERS

    name = job.spec["tracker"]["name"]
    cost = TRACKERS.get(name).relative_cost if name in TRACKERS else 1.0
    return t * cost


def _is_failure(status: str, error: str | None) -> bool:
    """A job that failed, or timed out with an error (not a run that merely took long)."""
    return status == "failed" or (status == "timeout" and bool(error))
