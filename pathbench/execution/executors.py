"""Executors: where and how jobs run, each isolated, with wall-clock limits.

Three executors run the same job function (:func:`pathbench.campaign.job.execute`):

``serial``
    In this process, one job after the other (for debugging). A wall-clock
    limit is enforced with ``SIGALRM`` where available; a job that kills the
    process kills the run.
``process`` (default)
    A pool of worker processes, created once and reused, jobs sent in chunks; a worker
    that dies or runs past the limit fails or times out its job and is replaced
    (:mod:`pathbench.execution.pool`).
``dask``
    Jobs are submitted to a ``dask.distributed`` cluster; results come back to the
    client, which alone writes files; a job whose worker dies runs once more
    (:mod:`pathbench.execution.dask`).

This module holds the serial executor and what the three share (the timeout outcome, the
trace handling, a worker's warm-up). Results are handed to a callback the moment they arrive
(the runner writes them). Which runs keep their trace is decided per job before dispatch (``keep``:
:mod:`pathbench.campaign.trace_policy`); a trace not kept is dropped in the worker.
"""

from __future__ import annotations

import os
import signal
import socket
import threading
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from pathbench.campaign.job import Job, Outcome, execute, failed
from pathbench.core.errors import MachineError, is_machine_fault
from pathbench.core.plugins import PluginSource, load_plugin

OnResult = Callable[[Job, Outcome], None]
EXECUTORS = ("serial", "process", "dask")


@dataclass(frozen=True)
class MachineFault:
    """A fault of the machine met while running a job (a full disk, a folder it may not
    write): a worker sends it instead of the job's outcome, and the run stops with a
    :class:`~pathbench.core.errors.MachineError` (no job is blamed for it)."""

    job_id: str
    errno: int | None
    strerror: str
    filename: str | None
    where: str

    @classmethod
    def of(cls, exc: OSError, job_id: str, where: str) -> MachineFault:
        return cls(job_id, exc.errno, exc.strerror or str(exc), exc.filename, where)

    def error(self) -> MachineError:
        exc = OSError(self.errno, self.strerror)
        exc.filename = self.filename
        return MachineError(exc, f"{self.where}, running job {self.job_id}")


def _this_worker() -> str:
    return f"worker {os.getpid()} on {socket.gethostname()}"


def run_job(
    job: Job,
    keep: str,
    dest: str | None,
    where: Callable[[], str] = _this_worker,
    prepare: Callable[[], None] | None = None,
) -> Outcome | MachineFault:
    """A worker's job (after ``prepare``, the worker's set-up, if any): its outcome with its
    trace settled (:func:`settle_trace`), or the machine's fault that stopped it, told
    ``where`` (asked only then)."""
    try:
        if prepare is not None:
            prepare()
        return settle_trace(execute(job), keep, dest)
    except OSError as exc:
        if not is_machine_fault(exc):
            raise
        return MachineFault.of(exc, job.job_id, where())


class JobTimeout(BaseException):
    """Raised in a serial job that exceeds its wall-clock limit (a BaseException, so that
    the job's own error isolation does not turn it into a failure)."""


def timeout_outcome(job: Job, limit: float) -> Outcome:
    return failed(
        job,
        f"wall-clock limit of {limit:g} s exceeded",
        f"job exceeded the wall-clock limit of {limit:g} s",
        limit,
        status="timeout",
    )


def settle_trace(out: Outcome, keep: str, dest: str | None) -> Outcome:
    """A job's outcome with its trace dropped (``keep`` ``never``, or ``failed`` on a run
    that ended ok), or written to ``dest`` (then ``trace_written``), or left in it."""
    if out.trace is None:
        return out
    if keep == "never" or (keep == "failed" and out.status == "ok"):
        return out.replace(trace=None)
    if dest is not None:
        from pathbench.results.files import write_job_trace

        write_job_trace(dest, out.trace, out.id)
        return out.replace(trace=None, trace_written=True)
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
                out = run_job(job, kept, dest, lambda: "this process")
                if isinstance(out, MachineFault):
                    raise out.error()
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
    """Import the simulator and load its compiled kernels (:mod:`pathbench.core.jit`: about
    0.5 s once per process) before the first job, so that no job's time includes it."""
    from pathbench.sim.loop import compile_kernels

    compile_kernels()
