"""Running jobs: executors, isolation, timeouts, resume.

Three executors run the same job function (:func:`pathbench.job.execute`):

``serial``
    In this process, one job after the other (for debugging). A wall-clock
    limit is enforced with ``SIGALRM`` where available; a job that kills the
    process kills the run.
``process`` (default)
    A pool of worker processes, created once and reused (forked on Linux, so
    they start at once; spawned elsewhere). Each worker runs one
    job at a time, so the parent always knows which job a worker holds: a job
    that raises becomes ``failed`` (inside the worker); a worker that dies
    (segfault, ``os._exit``, OOM kill) fails its job and is replaced; a job
    past its wall-clock limit has its worker killed, is recorded ``timeout``
    and the worker is replaced.
``dask``
    Jobs are submitted to a ``dask.distributed`` cluster (``address``, or a
    local cluster of ``workers`` processes). Results come back to the client,
    which alone writes files, so workers need no shared disk. A dead worker's
    job is retried by Dask and recorded ``failed`` if it keeps killing workers;
    a job past its limit is recorded ``timeout`` and its worker restarted.

Results are handed to a callback the moment they arrive; :func:`run_campaign`
writes each one atomically, so an interrupted run loses nothing and a rerun
resumes.
"""

from __future__ import annotations

import contextlib
import math
import multiprocessing as mp
import os
import signal
import time
from collections import Counter, deque
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from multiprocessing.connection import Connection, wait
from pathlib import Path
from typing import Any, Protocol

from pathbench.campaign import Campaign
from pathbench.errors import ConfigError, PathbenchError
from pathbench.job import Job, execute, failed
from pathbench.plugins import PluginSource, load_plugin
from pathbench.store import ResultsDir, write_text

OnResult = Callable[[Job, dict[str, Any]], None]
EXECUTORS = ("serial", "process", "dask")


class JobTimeout(BaseException):
    """Raised in a serial job that exceeds its wall-clock limit (a BaseException, so that
    the job's own error isolation does not turn it into a failure)."""


def timeout_outcome(job: Job, limit: float) -> dict[str, Any]:
    return failed(
        job,
        f"wall-clock limit of {limit:g} s exceeded",
        f"job exceeded the wall-clock limit of {limit:g} s",
        limit,
        status="timeout",
    )


# --------------------------------------------------------------------------- serial
def run_serial(
    jobs: Sequence[Job],
    on_result: OnResult,
    *,
    timeout: float,
    plugins: Sequence[PluginSource] = (),
) -> None:
    """Run jobs in this process."""
    for p in plugins:
        load_plugin(p)
    use_alarm = hasattr(signal, "setitimer") and _main_thread()

    def _alarm(signum: int, frame: Any) -> None:
        raise JobTimeout

    old = signal.signal(signal.SIGALRM, _alarm) if use_alarm else None
    try:
        for job in jobs:
            try:
                if use_alarm:
                    signal.setitimer(signal.ITIMER_REAL, timeout)
                out = execute(job)
            except JobTimeout:
                out = timeout_outcome(job, timeout)
            finally:
                if use_alarm:
                    signal.setitimer(signal.ITIMER_REAL, 0)
            on_result(job, out)
    finally:
        if use_alarm:
            signal.signal(signal.SIGALRM, old)


def _main_thread() -> bool:
    import threading

    return threading.current_thread() is threading.main_thread()


# --------------------------------------------------------------------------- process pool
READY = "ready"


def _worker_main(conn: Connection, plugins: Sequence[PluginSource]) -> None:
    """A pool worker: say ready, then receive job specs and send outcomes until told to stop."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent handles Ctrl-C
    for p in plugins:
        load_plugin(p)
    import pathbench.sim  # noqa: F401  (import before the first job, not during it)

    try:
        conn.send(READY)
    except (BrokenPipeError, OSError):
        return
    parent = os.getppid()
    while True:
        try:
            # a forked worker holds copies of the parent's pipe ends, so a killed parent
            # gives no EOF: look for being orphaned while waiting
            while not conn.poll(1.0):
                if os.getppid() != parent:
                    return
            msg = conn.recv()
        except (EOFError, OSError):
            return
        if msg is None:
            return
        out = execute(Job(spec=msg))
        try:
            conn.send(out)
        except (BrokenPipeError, EOFError, OSError):
            return


@dataclass
class _Worker:
    proc: Any
    conn: Connection
    ready: bool = False
    job: Job | None = None
    started: float = 0.0


def default_start_method() -> str:
    """``fork`` on Linux from a single-threaded parent (no start-up cost), else ``spawn``."""
    import sys
    import threading

    if sys.platform.startswith("linux") and threading.active_count() == 1:
        return "fork"
    return "spawn"


class ProcessPool:
    """A pool of ``n`` worker processes that survives crashing and hanging jobs.

    Parameters
    ----------
    n
        Number of workers.
    plugins
        Plugins every worker loads.
    start_method
        ``fork``, ``spawn`` or ``forkserver``; default :func:`default_start_method`.

    Raises
    ------
    PathbenchError
        From :meth:`run`, if workers die before they are ready (they cannot start).
    """

    def __init__(self, n: int, plugins: Sequence[PluginSource] = (),
                 start_method: str | None = None) -> None:  # fmt: skip
        self.n = max(1, int(n))
        self.plugins = list(plugins)
        self.ctx = mp.get_context(start_method or default_start_method())
        self.workers: list[_Worker] = [self._spawn() for _ in range(self.n)]
        self.replaced = 0
        self.start_failures = 0

    def _spawn(self) -> _Worker:
        parent, child = self.ctx.Pipe(duplex=True)
        proc = self.ctx.Process(target=_worker_main, args=(child, self.plugins), daemon=True)
        proc.start()
        child.close()
        return _Worker(proc, parent)

    def _replace(self, w: _Worker) -> _Worker:
        with contextlib.suppress(Exception):
            w.conn.close()
        if w.proc.is_alive():
            w.proc.kill()
        w.proc.join(timeout=5)
        self.replaced += 1
        nw = self._spawn()
        self.workers[self.workers.index(w)] = nw
        return nw

    def _starting(self, w: _Worker, ready: set[Any]) -> None:
        """Handle a worker that has not said it is ready yet."""
        if w.conn in ready:
            try:
                msg = w.conn.recv()
            except (EOFError, OSError):
                msg = None
            if msg == READY:
                w.ready = True
                return
        if w.conn in ready or w.proc.sentinel in ready:
            w.proc.join(timeout=5)
            code = w.proc.exitcode
            self.start_failures += 1
            if self.start_failures >= 3:
                raise PathbenchError(
                    f"worker processes cannot start ({_exit_text(code)}); run with "
                    "--executor serial to see the error"
                )
            self._replace(w)

    def run(self, jobs: Sequence[Job], on_result: OnResult, *, timeout: float) -> None:
        """Run ``jobs``; ``on_result`` is called in this process as each finishes."""
        pending = deque(jobs)
        while pending or any(w.job is not None for w in self.workers):
            for w in self.workers:
                if w.ready and w.job is None and pending:
                    job = pending.popleft()
                    try:
                        w.conn.send(job.spec)
                    except (BrokenPipeError, OSError):
                        pending.appendleft(job)
                        self._replace(w)
                        continue
                    w.job = job
                    w.started = time.monotonic()
            busy = [w for w in self.workers if w.job is not None]
            starting = [w for w in self.workers if not w.ready]
            watched = busy + starting
            if not watched:
                continue
            now = time.monotonic()
            wait_s = min((w.started + timeout - now for w in busy), default=1.0)
            handles = [h for w in watched for h in (w.conn, w.proc.sentinel)]
            ready = set(wait(handles, timeout=max(0.0, wait_s) + 0.01))
            now = time.monotonic()
            for w in starting:
                self._starting(w, ready)
            for w in busy:
                job = w.job
                assert job is not None
                if w.conn in ready or w.proc.sentinel in ready:
                    out = None
                    if w.conn in ready:
                        try:
                            out = w.conn.recv()
                        except (EOFError, OSError):
                            out = None
                    if out is not None:
                        w.job = None
                        on_result(job, out)
                        continue
                    w.proc.join(timeout=5)
                    why = _exit_text(w.proc.exitcode)
                    self._replace(w)
                    on_result(job, failed(job, f"worker process died ({why})",
                                          f"the worker running this job died: {why}",
                                          now - w.started))  # fmt: skip
                elif now - w.started > timeout:
                    self._replace(w)
                    on_result(job, timeout_outcome(job, timeout))

    def close(self) -> None:
        """Stop every worker."""
        for w in self.workers:
            with contextlib.suppress(Exception):
                w.conn.send(None)
        deadline = time.monotonic() + 5
        for w in self.workers:
            w.proc.join(timeout=max(0.0, deadline - time.monotonic()))
            if w.proc.is_alive():
                w.proc.kill()
                w.proc.join(timeout=5)
            with contextlib.suppress(Exception):
                w.conn.close()

    def __enter__(self) -> ProcessPool:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _exit_text(code: int | None) -> str:
    if code is None:
        return "unknown exit"
    if code < 0:
        try:
            return f"killed by signal {signal.Signals(-code).name}"
        except ValueError:
            return f"killed by signal {-code}"
    return f"exit code {code}"


# --------------------------------------------------------------------------- dask
def _dask_job(spec: dict[str, Any], plugins: list[PluginSource]) -> dict[str, Any]:
    for p in plugins:
        load_plugin(p)
    return execute(Job(spec=spec))


@contextlib.contextmanager
def dask_client(address: str | None, workers: int) -> Iterator[Any]:
    """A ``distributed.Client``: to ``address``, or to a new local cluster."""
    try:
        import logging

        from distributed import Client, LocalCluster
    except ImportError:
        raise ConfigError(
            "the dask executor needs dask.distributed: pip install 'pathbench[dask]'"
        ) from None
    if address:
        try:
            client = Client(address, timeout="10s")
        except (OSError, TimeoutError) as exc:
            raise ConfigError(f"cannot reach the Dask scheduler at {address}: {exc}") from None
        try:
            yield client
        finally:
            client.close()
        return
    import dask

    # a job that kills its worker fails at once (as in the process pool), not after retries;
    # a worker holds only the task it runs (saturation 1.0), so no other job dies with it
    cfg = {
        "distributed.scheduler.allowed-failures": 0,
        "distributed.scheduler.worker-saturation": 1.0,
    }
    with dask.config.set(cfg):
        cluster = LocalCluster(
            n_workers=workers,
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
            silence_logs=logging.CRITICAL,
        )
    client = Client(cluster)
    try:
        yield client
    finally:
        client.close()
        cluster.close()


def run_dask(
    jobs: Sequence[Job],
    on_result: OnResult,
    *,
    timeout: float,
    client: Any,
    plugins: Sequence[PluginSource] = (),
) -> None:
    """Run jobs on a Dask cluster through ``client``."""
    from distributed import wait as dwait

    plugs = list(plugins)
    futures: dict[Any, tuple[Job, float]] = {}
    for job in jobs:
        fut = client.submit(
            _dask_job, job.spec, plugs, key=f"pathbench-{job.job_id}", pure=False, retries=0
        )
        futures[fut] = (job, math.nan)
    running_since: dict[Any, float] = {}
    running_on: dict[Any, str] = {}
    while futures:
        try:
            done, _ = dwait(list(futures), timeout=0.5, return_when="FIRST_COMPLETED")
        except TimeoutError:  # nothing finished within the poll interval
            done = set()
        now = time.monotonic()
        for fut in done:
            job, _ = futures.pop(fut)
            running_since.pop(fut, None)
            try:
                out = fut.result()
            except Exception as exc:
                name = type(exc).__name__
                why = "worker process died (KilledWorker)" if name == "KilledWorker" else (
                    f"{name}: {exc}")  # fmt: skip
                out = failed(job, why, f"the Dask task failed: {name}: {exc}")
            on_result(job, out)
            fut.release()
        if not futures:
            break
        # wall-clock limits, counted from when a task started processing
        processing = client.processing()
        keys_running = {k: w for w, ks in processing.items() for k in ks}
        for fut, (job, _) in list(futures.items()):
            if fut.key in keys_running:
                where = running_on.get(fut)
                if where != keys_running[fut.key]:  # (re)started on this worker: clock restarts
                    running_on[fut] = keys_running[fut.key]
                    running_since[fut] = now
                started = running_since[fut]
                if now - started > timeout:
                    worker = keys_running[fut.key]
                    futures.pop(fut)
                    running_since.pop(fut, None)
                    fut.cancel()
                    with contextlib.suppress(Exception):
                        client.restart_workers([worker], timeout=30)
                    on_result(job, timeout_outcome(job, timeout))


# --------------------------------------------------------------------------- campaign
class Progress(Protocol):
    """What :func:`run_campaign` reports to (the CLI renders it)."""

    def start(self, total: int, skipped: int) -> None: ...
    def update(self, record: dict[str, Any], counts: Counter[str]) -> None: ...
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
    from pathbench.registry import suggest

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

    Raises
    ------
    ConfigError
        Unknown executor, ``--only`` axis, or a folder holding another campaign.
    """
    if executor not in EXECUTORS:
        from pathbench.registry import suggest

        raise ConfigError(
            f"unknown executor '{executor}'",
            key="--executor",
            hint=suggest(executor, list(EXECUTORS)),
        )
    only = only or {}
    check_only(campaign, only)
    res = ResultsDir(out or Path("results") / campaign.name)
    old = res.manifest()
    if old is not None and old.get("campaign_hash") != campaign.campaign_hash and not force:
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
    res.prepare()
    res.clean_temporaries()
    import yaml

    write_text(res.root / "campaign.yaml", yaml.safe_dump(campaign.resolved, sort_keys=False))
    timeout = float(job_timeout_s or campaign.job_timeout_s)
    n_workers = max(1, workers or os.cpu_count() or 1)
    all_jobs = campaign.expand()
    selected = [j for j in all_jobs if _matches(j, only)]
    finished = res.finished_ids()
    ids = {j.job_id for j in all_jobs}
    todo: list[Job] = []
    for job in selected:
        if job.job_id in finished:
            if not rerun_failed:
                continue
            rec = res.record(job.job_id)
            if rec is not None and not _is_failure(rec):
                continue
        todo.append(job)
    todo.sort(key=estimated_cost, reverse=True)  # longest first: no long job left for the end
    summary = RunSummary(res.root, len(selected), len(selected) - len(todo), len(todo))
    # records of jobs no longer in the campaign; scored external drives are kept, not stale
    summary.stale = sum(
        1
        for jid in finished - ids
        if ((res.record(jid) or {}).get("spec") or {}).get("source") != "external"
    )
    started = _now_iso()
    info = {
        "campaign": campaign.name,
        "campaign_hash": campaign.campaign_hash,
        "campaign_file": campaign.source,
        "jobs": len(all_jobs),
        "started": started,
        "executor": executor,
        "workers": n_workers if executor != "serial" else 1,
    }
    res.write_manifest({**info, "finished": None, "state": "running"})
    counts: Counter[str] = Counter()
    todo_ids = {t.job_id for t in todo}
    for job in selected:
        if job.job_id not in todo_ids:
            rec = res.record(job.job_id)
            if rec is not None:
                counts[rec["status"]] += 1
    if progress:
        progress.start(len(selected), summary.skipped)

    def on_result(job: Job, outcome: dict[str, Any]) -> None:
        rec = res.write_outcome(job, outcome)
        counts[rec["status"]] += 1
        summary.counts[rec["status"]] += 1
        if _is_failure(rec):
            summary.failures.append((job.job_id, rec.get("reason") or ""))
        if progress:
            progress.update(rec, counts)

    t0 = time.perf_counter()
    state = "finished"
    try:
        if todo:
            if executor == "serial":
                run_serial(todo, on_result, timeout=timeout, plugins=campaign.plugins)
            elif executor == "process":
                with ProcessPool(min(n_workers, len(todo)), campaign.plugins) as pool:
                    pool.run(todo, on_result, timeout=timeout)
            else:
                with dask_client(address, n_workers) as client:
                    run_dask(
                        todo, on_result, timeout=timeout, client=client, plugins=campaign.plugins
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
        rows = res.write_metrics(all_jobs, campaign.units)
        all_counts: Counter[str] = Counter()
        for job in all_jobs:
            rec = res.record(job.job_id)
            if rec is not None:
                all_counts[rec["status"]] += 1
        res.write_manifest(
            {
                **info,
                "finished": _now_iso(),
                "state": state,
                "wall_s": summary.wall_s,
                "rows": rows,
                "counts": dict(all_counts),
                "missing": len(all_jobs) - rows,
            }
        )
    return summary


_LENGTHS: dict[str, float] = {}


def estimated_cost(job: Job) -> float:
    """Rough wall time of a job (simulated time × tracker cost), for dispatch order only."""
    from pathbench.runspec import canonical_json

    c = job.spec["course"]
    key = canonical_json(c)
    if key not in _LENGTHS:
        try:
            from pathbench.courses import build_course

            _LENGTHS[key] = build_course(c["kind"], c["params"]).length
        except Exception:  # a broken course fails in its job, not here
            _LENGTHS[key] = 100.0
    duration = job.spec["sim"].get("duration_s")
    t = duration if duration else _LENGTHS[key] / max(float(job.spec["speed_kmh"]) / 3.6, 0.5)
    from pathbench.trackers import TRACKERS

    name = job.spec["tracker"]["name"]
    cost = TRACKERS.get(name).relative_cost if name in TRACKERS else 1.0
    return t * cost


def _is_failure(rec: dict[str, Any]) -> bool:
    return rec["status"] == "failed" or (rec["status"] == "timeout" and rec.get("error"))


def _now_iso() -> str:
    import datetime

    return datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")
