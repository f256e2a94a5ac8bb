"""Executors: where and how jobs run, each isolated, with wall-clock limits.

Three executors run the same job function (:func:`pathbench.campaign.job.execute`):

``serial``
    In this process, one job after the other (for debugging). A wall-clock
    limit is enforced with ``SIGALRM`` where available; a job that kills the
    process kills the run.
``process`` (default)
    A pool of worker processes, created once and reused (forked on Linux, so
    they start at once; spawned elsewhere). Jobs go out in *chunks* (sized from the
    measured job time to about :data:`CHUNK_S` of work, at most :data:`CHUNK_MAX`
    jobs, and small enough near the end that no worker is left with the tail), and
    each outcome comes back the moment its job ends, in order, so the parent always
    knows which job a worker is running: a job that raises becomes ``failed``
    (inside the worker); a worker that dies (segfault, ``os._exit``, OOM kill)
    fails the job it was running, is replaced, and the rest of its chunk goes back
    to the queue; a job past its wall-clock limit has its worker killed, is recorded
    ``timeout``, and the rest of its chunk is re-queued the same way. Workers write
    the traces they keep into the results folder themselves (the same machine), so
    the parent writes only the records.
``dask``
    Jobs are submitted to a ``dask.distributed`` cluster (``address``, or a
    local cluster of ``workers`` processes). Results come back to the client,
    which alone writes files, so workers need no shared disk. A job whose worker
    dies under it (or is restarted, or its connection lost) runs once more, on
    another worker: it may have been another job's doing; if its second worker
    dies too it is recorded ``failed``. A job past its limit is recorded
    ``timeout`` and its worker restarted.

Results are handed to a callback the moment they arrive (the runner writes them). Which
runs keep their trace is decided per job before dispatch (``keep``:
:mod:`pathbench.campaign.trace_policy`); a trace not kept is dropped in the worker.
"""

from __future__ import annotations

import contextlib
import math
import multiprocessing as mp
import os
import signal
import sys
import threading
import time
from collections import deque
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from multiprocessing.connection import Connection, wait
from typing import Any

from pathbench.campaign.job import Job, execute, failed
from pathbench.campaign.joblist import JobQueue
from pathbench.core import codegen
from pathbench.core.errors import ConfigError, PathbenchError
from pathbench.core.plugins import PluginSource, load_plugin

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


def settle_trace(out: dict[str, Any], keep: str, dest: str | None) -> dict[str, Any]:
    """A job's outcome with its trace dropped (``keep`` ``never``, or ``failed`` on a run
    that ended ok), or written to ``dest`` (then ``trace_written``), or left in it."""
    tr = out.get("trace")
    if tr is None:
        return out
    if keep == "never" or (keep == "failed" and out["status"] == "ok"):
        return {**out, "trace": None}
    if dest is not None:
        from pathbench.results.store import write_job_trace

        write_job_trace(dest, tr, out["id"])
        return {**out, "trace": None, "trace_written": True}
    return out


def _task(job: Job, keep: Mapping[str, str] | None, trace_dir: str | None) -> tuple:
    """What a worker needs for one job: its spec, what to do with its trace, where."""
    dest = None if trace_dir is None else os.path.join(trace_dir, f"{job.job_id}.parquet")
    return job.spec, (keep or {}).get(job.job_id, "always"), dest


# --------------------------------------------------------------------------- serial
def run_serial(
    jobs: Sequence[Job],
    on_result: OnResult,
    *,
    timeout: float,
    plugins: Sequence[PluginSource] = (),
    keep: Mapping[str, str] | None = None,
    trace_dir: str | None = None,
) -> None:
    """Run jobs in this process."""
    for p in plugins:
        load_plugin(p)
    use_alarm = hasattr(signal, "setitimer") and (
        threading.current_thread() is threading.main_thread()
    )
    _warm()

    def _alarm(signum: int, frame: Any) -> None:
        raise JobTimeout

    old = signal.signal(signal.SIGALRM, _alarm) if use_alarm else None
    try:
        for job in jobs:
            try:
                if use_alarm:
                    signal.setitimer(signal.ITIMER_REAL, timeout)
                _, kept, dest = _task(job, keep, trace_dir)
                out = settle_trace(execute(job), kept, dest)
            except JobTimeout:
                out = timeout_outcome(job, timeout)
            finally:
                if use_alarm:
                    signal.setitimer(signal.ITIMER_REAL, 0)
            on_result(job, out)
    finally:
        if use_alarm:
            signal.signal(signal.SIGALRM, old)


def _warm() -> None:
    """Import the simulator and load its compiled vehicle model (:mod:`pathbench.core.jit`: about
    0.5 s once per process) before the first job, so that no job's time includes it."""
    import pathbench.sim.loop  # noqa: F401
    from pathbench.model.vehicle.models import compiled

    compiled()


# --------------------------------------------------------------------------- process pool
READY = "ready"


def _worker_main(conn: Connection, plugins: Sequence[PluginSource]) -> None:
    """A pool worker: say ready, then receive job specs and send outcomes until told to stop."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent handles Ctrl-C
    codegen.quiet()  # the parent reports a missing compiler, once
    for p in plugins:
        load_plugin(p)
    _warm()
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
        for spec, keep, dest in msg:  # a chunk: each outcome goes back as its job ends
            out = settle_trace(execute(Job(spec=spec)), keep, dest)
            try:
                conn.send(out)
            except (BrokenPipeError, EOFError, OSError):
                return


@dataclass
class _Worker:
    proc: Any
    conn: Connection
    ready: bool = False
    #: the jobs of the chunk it holds that have not come back yet; the first is running
    chunk: deque[Job] = field(default_factory=deque)
    started: float = 0.0  # when the running job started [monotonic s]

    @property
    def job(self) -> Job | None:
        return self.chunk[0] if self.chunk else None


#: a chunk holds about this much work [s] …
CHUNK_S = 0.25
#: … and at most this many jobs
CHUNK_MAX = 64


def chunk_size(mean_job_s: float | None, pending: int, workers: int) -> int:
    """Jobs in the next chunk: about :data:`CHUNK_S` of work (1 until a job's time is
    known), at most :data:`CHUNK_MAX`, and at most a quarter of each worker's share of
    what is left, so that the end of a run is spread over the workers."""
    if not mean_job_s or mean_job_s <= 0:
        return 1
    n = int(CHUNK_S / mean_job_s)
    return max(1, min(n, CHUNK_MAX, pending // (4 * max(workers, 1))))


def default_start_method() -> str:
    """``fork`` on Linux from a single-threaded parent (no start-up cost), else ``spawn``."""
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

    def __init__(
        self, n: int, plugins: Sequence[PluginSource] = (), start_method: str | None = None
    ) -> None:
        self.n = max(1, int(n))
        self.plugins = list(plugins)
        self.ctx = mp.get_context(start_method or default_start_method())
        self.workers: list[_Worker] = [self._spawn() for _ in range(self.n)]
        self.replaced = 0
        self.start_failures = 0
        self.largest_chunk = 0  # the most jobs sent to a worker at once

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

    def run(
        self,
        jobs: Sequence[Job],
        on_result: OnResult,
        *,
        timeout: float,
        keep: Mapping[str, str] | None = None,
        trace_dir: str | None = None,
    ) -> None:
        """Run ``jobs``; ``on_result`` is called in this process as each finishes."""
        pending = JobQueue(jobs)
        walls: deque[float] = deque(maxlen=50)  # the last job times, for the chunk size
        while pending or any(w.chunk for w in self.workers):
            for w in self.workers:
                if w.ready and not w.chunk and pending:
                    mean = sum(walls) / len(walls) if walls else None
                    n = chunk_size(mean, len(pending), self.n)
                    chunk = [pending.popleft() for _ in range(min(n, len(pending)))]
                    try:
                        w.conn.send([_task(j, keep, trace_dir) for j in chunk])
                    except (BrokenPipeError, OSError):
                        pending.extendleft(reversed(chunk))
                        self._replace(w)
                        continue
                    w.chunk = deque(chunk)
                    w.started = time.monotonic()
                    self.largest_chunk = max(self.largest_chunk, len(chunk))
            busy = [w for w in self.workers if w.chunk]
            starting = [w for w in self.workers if not w.ready]
            watched = busy + starting
            if not watched:
                continue
            now = time.monotonic()
            wait_s = min((w.started + timeout - now for w in busy), default=1.0)
            handles = [h for w in watched for h in (w.conn, w.proc.sentinel)]
            ready = set(wait(handles, timeout=max(0.0, wait_s) + 0.01))
            for w in starting:
                self._starting(w, ready)
            for w in busy:
                self._collect(w, ready, pending, on_result, timeout, walls)

    def _collect(
        self,
        w: _Worker,
        ready: set[Any],
        pending: JobQueue,
        on_result: OnResult,
        timeout: float,
        walls: deque[float],
    ) -> None:
        """Take what a busy worker has sent; handle its death or its running job's
        timeout (the rest of its chunk goes back to the front of the queue)."""
        while w.chunk and w.conn in ready and w.conn.poll():
            try:
                out = w.conn.recv()
            except (EOFError, OSError):
                break
            job = w.chunk.popleft()
            if isinstance(out.get("wall_s"), float) and math.isfinite(out["wall_s"]):
                walls.append(out["wall_s"])
            on_result(job, out)
            w.started = time.monotonic()
        if not w.chunk:
            return
        now = time.monotonic()
        job = w.chunk.popleft()
        if w.proc.sentinel in ready or (w.conn in ready and not w.proc.is_alive()):
            w.proc.join(timeout=5)
            why = _exit_text(w.proc.exitcode)
            rest = list(w.chunk)
            self._replace(w)
            pending.extendleft(reversed(rest))
            on_result(
                job,
                failed(
                    job,
                    f"worker process died ({why})",
                    f"the worker running this job died: {why}",
                    now - w.started,
                ),
            )
        elif now - w.started > timeout:
            rest = list(w.chunk)
            self._replace(w)
            pending.extendleft(reversed(rest))
            on_result(job, timeout_outcome(job, timeout))
        else:
            w.chunk.appendleft(job)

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
def _dask_job(
    spec: dict[str, Any], plugins: list[PluginSource], keep: str = "always"
) -> dict[str, Any]:
    codegen.quiet()  # the client reports a missing compiler, once
    for p in plugins:
        load_plugin(p)
    _warm()  # once per worker process
    return settle_trace(execute(Job(spec=spec)), keep, None)  # a kept trace goes back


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

    # no retries by Dask itself (run_dask retries a job whose worker died once, itself);
    # a worker holds only the task it runs (saturation 1.0), so few other jobs die with it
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


#: task errors of the cluster rather than of the job: the job runs once more
RETRIED = ("KilledWorker", "CancelledError", "CommClosedError")


def _dask_chunk(
    tasks: list[tuple[dict[str, Any], str]], plugins: list[PluginSource]
) -> list[dict[str, Any]]:
    """A chunk of jobs in one Dask task: their outcomes, in order."""
    return [_dask_job(spec, plugins, keep) for spec, keep in tasks]


class _DaskRun:
    """One :func:`run_dask`: the futures in flight (a job alone, or a chunk of them), the
    retries and the wall-clock limits."""

    def __init__(
        self,
        client: Any,
        on_result: OnResult,
        timeout: float,
        plugins: list[PluginSource],
        keep: Mapping[str, str] | None,
    ) -> None:
        self.client, self.on_result, self.timeout = client, on_result, timeout
        self.plugins, self.keep = plugins, keep or {}
        self.futures: dict[Any, list[Job]] = {}
        self.single: set[Any] = set()
        self.attempts: dict[str, int] = {}
        self.running_since: dict[Any, float] = {}
        self.running_on: dict[Any, str] = {}
        self.chunks = 0

    def submit(self, job: Job) -> None:
        """One job as its own task (retried once if its worker dies under it)."""
        n = self.attempts.get(job.job_id, 0)
        self.attempts[job.job_id] = n + 1
        key = f"pathbench-{job.job_id}" + (f"-retry{n}" if n else "")
        kept = self.keep.get(job.job_id, "always")
        fut = self.client.submit(
            _dask_job, job.spec, self.plugins, kept, key=key, pure=False, retries=0
        )
        self.futures[fut] = [job]
        self.single.add(fut)

    def submit_chunk(self, chunk: list[Job]) -> None:
        """Several jobs as one task; if it fails or passes the limit, its jobs run again
        one by one (so only the job at fault is recorded failed or timed out)."""
        if len(chunk) == 1:
            self.submit(chunk[0])
            return
        tasks = [(j.spec, self.keep.get(j.job_id, "always")) for j in chunk]
        key = f"pathbench-chunk-{chunk[0].job_id}-{len(chunk)}"
        fut = self.client.submit(_dask_chunk, tasks, self.plugins, key=key, pure=False, retries=0)
        self.futures[fut] = chunk
        self.chunks += 1

    def settle(self, fut: Any) -> None:
        """Hand a finished future's outcomes on (or retry its jobs)."""
        jobs = self.futures.pop(fut)
        self.running_since.pop(fut, None)
        single = fut in self.single
        self.single.discard(fut)
        try:
            outs = [fut.result()] if single else fut.result()
        except Exception as exc:
            name = type(exc).__name__
            if not single:  # which job was at fault is not known: each runs alone
                for job in jobs:
                    self.submit(job)
            elif name in RETRIED and self.attempts.get(jobs[0].job_id, 1) < 2:
                # a worker died or was restarted under this job: it may not be this job's
                # doing (another job killed it, or a hang's restart took it), so it runs
                # once more; a job that kills its worker kills the second one too
                self.submit(jobs[0])
            else:
                why = (
                    "worker process died (KilledWorker)"
                    if name == "KilledWorker"
                    else (f"{name}: {exc}")
                )
                self.on_result(
                    jobs[0], failed(jobs[0], why, f"the Dask task failed: {name}: {exc}")
                )
            fut.release()
            return
        for job, out in zip(jobs, outs, strict=True):
            self.on_result(job, out)
        fut.release()

    def check_limits(self, now: float) -> None:
        """Wall-clock limits, counted from when a task started processing: a job past its
        limit is recorded ``timeout``, a chunk past it has its jobs run one by one; the
        worker is restarted either way."""
        processing = self.client.processing()
        keys_running = {k: w for w, ks in processing.items() for k in ks}
        for fut, jobs in list(self.futures.items()):
            if fut.key not in keys_running:
                continue
            if self.running_on.get(fut) != keys_running[fut.key]:  # (re)started: clock restarts
                self.running_on[fut] = keys_running[fut.key]
                self.running_since[fut] = now
            if now - self.running_since[fut] <= self.timeout:
                continue
            single = fut in self.single
            self.futures.pop(fut)
            self.single.discard(fut)
            self.running_since.pop(fut, None)
            fut.cancel()
            with contextlib.suppress(Exception):
                self.client.restart_workers([keys_running[fut.key]], timeout=30)
            if single:
                self.on_result(jobs[0], timeout_outcome(jobs[0], self.timeout))
            else:
                for job in jobs:
                    self.submit(job)


#: jobs sent to a Dask cluster ahead of their results
IN_FLIGHT = 2000


def run_dask(
    jobs: Sequence[Job],
    on_result: OnResult,
    *,
    timeout: float,
    client: Any,
    plugins: Sequence[PluginSource] = (),
    keep: Mapping[str, str] | None = None,
    chunk: int = 1,
) -> int:
    """Run jobs on a Dask cluster through ``client``, ``chunk`` jobs per task; outcomes come
    back to the client a chunk at a time (kept traces with them: the client writes them, so
    workers need no shared disk). A chunk that fails (a worker died) or passes the wall-clock
    limit has its jobs run again one by one, so that the job at fault alone is recorded.
    Chunks are sent as others finish (about :data:`IN_FLIGHT` jobs out). Returns the number
    of chunk tasks sent."""
    from distributed import wait as dwait

    run = _DaskRun(client, on_result, timeout, list(plugins), keep)
    step = max(1, int(chunk))
    pending = JobQueue(jobs)
    # about IN_FLIGHT jobs out at a time (at least two chunks per worker thread): enough that
    # no worker waits for its next task, few enough that the client does not hold a whole
    # campaign's specs (10⁵ jobs would be ~250 MB)
    flight, counted = 2, -math.inf
    while pending or run.futures:
        if time.monotonic() - counted > 2.0:  # workers may join (or leave) during the run
            threads = max(1, sum(client.nthreads().values()))
            flight, counted = max(2 * threads, -(-IN_FLIGHT // step)), time.monotonic()
        while pending and len(run.futures) < flight:
            run.submit_chunk([pending.popleft() for _ in range(min(step, len(pending)))])
        try:
            done, _ = dwait(list(run.futures), timeout=0.5, return_when="FIRST_COMPLETED")
        except TimeoutError:  # nothing finished within the poll interval
            done = set()
        for fut in done:
            run.settle(fut)
        if run.futures:
            run.check_limits(time.monotonic())
    return run.chunks
