"""The ``dask`` executor: jobs submitted to a ``dask.distributed`` cluster (``address``, or a
local cluster of ``workers`` processes).

Results come back to the client, which alone writes files, so workers need no shared disk. A
job whose worker dies under it (or is restarted, or its connection lost) runs once more, on
another worker: it may have been another job's doing; if its second worker dies too it is
recorded ``failed``. A job past its limit is recorded ``timeout`` and its worker restarted.
(:mod:`pathbench.execution.executors` has the overview and the parts the executors share.)
"""

from __future__ import annotations

import contextlib
import math
import time
from collections.abc import Iterator, Mapping, Sequence
from typing import Any

from pathbench.campaign.job import Job, Outcome, failed
from pathbench.campaign.joblist import JobQueue
from pathbench.core import codegen
from pathbench.core.errors import ConfigError
from pathbench.core.plugins import PluginSource, load_plugin
from pathbench.execution.executors import (
    MachineFault,
    OnResult,
    _warm,
    run_job,
    timeout_outcome,
)


def _dask_job(
    spec: dict[str, Any], plugins: list[PluginSource], keep: str = "always"
) -> Outcome | MachineFault:
    codegen.quiet()  # the client reports a missing compiler, once

    def prepare() -> None:
        for p in plugins:
            load_plugin(p)
        _warm()  # once per worker process

    return run_job(Job(spec=spec), keep, None, _where, prepare)  # a kept trace goes back


def _where() -> str:
    """This Dask worker, for a machine fault's message."""
    import socket

    try:
        from distributed import get_worker

        return f"Dask worker {get_worker().address} on {socket.gethostname()}"
    except (ImportError, ValueError):
        return f"a Dask worker on {socket.gethostname()}"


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
            if isinstance(out, MachineFault):  # the machine's, not the job's: the run stops
                fut.release()
                raise out.error()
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
