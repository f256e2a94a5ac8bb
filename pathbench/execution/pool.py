"""The ``process`` executor: a pool of worker processes, created once and reused (forked on
Linux, so they start at once; spawned elsewhere).

Jobs go out in *chunks* (sized from the measured job time to about :data:`CHUNK_S` of work, at
most :data:`CHUNK_MAX` jobs, and small enough near the end that no worker is left with the
tail), and each outcome comes back the moment its job ends, in order, so the parent always
knows which job a worker is running: a job that raises becomes ``failed`` (inside the worker);
a worker that dies (segfault, ``os._exit``, OOM kill) fails the job it was running, is
replaced, and the rest of its chunk goes back to the queue; a job past its wall-clock limit
has its worker killed, is recorded ``timeout``, and the rest of its chunk is re-queued the
same way. Workers write the traces they keep into the results folder themselves (the same
machine), so the parent writes only the records. (:mod:`pathbench.execution.executors` has
the overview and the parts the executors share.)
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
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from multiprocessing.connection import Connection, wait
from typing import Any

from pathbench.campaign.job import Job, failed
from pathbench.campaign.joblist import JobQueue
from pathbench.core import codegen
from pathbench.core.errors import PathbenchError
from pathbench.core.plugins import PluginSource, load_plugin
from pathbench.execution.executors import (
    MachineFault,
    OnResult,
    _task,
    _warm,
    run_job,
    timeout_outcome,
)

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
            out = run_job(Job(spec=spec), keep, dest)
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
            if isinstance(out, MachineFault):  # the machine's, not the job's: the run stops
                raise out.error()
            if math.isfinite(out.wall_s):
                walls.append(out.wall_s)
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
