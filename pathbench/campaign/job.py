"""One job: a fully resolved, hashable run specification, and its execution.

A :class:`Job` holds everything needed to run one closed loop — the course
geometry parameters, the nominal vehicle, the plant, the controllers with all
their parameters, the simulation settings, noise and seed — as plain JSON-able
values, so a worker on another machine needs no files. Its :attr:`Job.job_id` is
a short hash of that canonical JSON plus the pathbench version: the same job has
the same id on every machine, whatever the worker count.

:func:`execute` runs a job and never raises: an exception becomes a ``failed``
:class:`Outcome` with its traceback text.
"""

from __future__ import annotations

import dataclasses
import math
import time
import traceback
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pathbench.core.errors import is_machine_fault
from pathbench.sim.runspec import RunSpec, canonical_json, spec_id, spec_seed

# trace columns kept in float64 in files (positions and times); the rest go float32
FLOAT64_COLUMNS = ("t", "s", "dist", "x", "y")


@dataclass(frozen=True, slots=True)
class Job:
    """A fully resolved job.

    Attributes
    ----------
    spec : dict
        ``course`` (name, kind, params), ``speed_kmh``, ``tracker`` (name,
        params), ``speed_controller`` (name, params), ``vehicle`` (nominal
        :class:`~pathbench.model.vehicle.params.VehicleParams` fields), ``plant``
        (the simulated car's fields), ``sim`` (SimSettings fields), ``noise``
        and ``seed``; and only when used (so that older jobs keep their ids)
        ``speed_profile``, ``sensors`` (SensorSpec fields: the controllers see
        the EKF estimate) and ``road`` (RoadSpec fields). JSON-able.
    axes : dict
        The user-facing coordinates of the job in its campaign (course name,
        speed, tracker, every gain as ``tracker.<gain>``, …): the columns of
        ``metrics.parquet``. Not part of the id.
    """

    spec: dict[str, Any]
    axes: dict[str, Any] = field(default_factory=dict, compare=False, hash=False)
    # the id, computed once (a campaign of 10⁵ jobs asks for each id several times);
    # slots: a job is ~150 bytes lighter than with an instance dict
    _id: str | None = field(default=None, init=False, repr=False, compare=False, hash=False)

    @property
    def job_id(self) -> str:
        """12 hex digits of SHA-256 over the canonical JSON of the spec and the pathbench
        version (:func:`~pathbench.sim.runspec.spec_id`)."""
        if self._id is None:
            object.__setattr__(self, "_id", spec_id(self.spec))
        return self._id  # type: ignore[return-value]

    @property
    def rng_seed(self) -> int:
        """The job's random seed, derived from its spec (not from order or worker)."""
        return spec_seed(self.spec)

    def run_spec(self) -> RunSpec:
        """The :class:`~pathbench.sim.runspec.RunSpec` of this job (not for external drives)."""
        return RunSpec.from_job(self.spec)

    def __hash__(self) -> int:
        return hash(self.job_id)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Job):
            return False
        return self.job_id == other.job_id and canonical_json(self.spec) == canonical_json(
            other.spec
        )


@dataclass(frozen=True)
class RunResult:
    """What a job's run gave, as both its :class:`Outcome` (in flight) and its
    :class:`~pathbench.results.records.Record` (kept) carry it.

    Attributes
    ----------
    id : str
        The job's id.
    status : str
        ``ok`` | ``diverged`` | ``timeout`` | ``failed``.
    reason : str
        Why a run that is not ``ok`` ended (one line).
    error : str or None
        Traceback text of a failed job.
    metrics : dict
        Metric name → value (NaN where a metric is undefined or the job failed).
    steps : int
        Simulation steps run.
    wall_s : float
        Wall-clock time of the job in its worker [s] (NaN if unknown).
    """

    id: str
    status: str
    reason: str = ""
    error: str | None = None
    metrics: dict[str, float] = field(default_factory=dict)
    steps: int = 0
    wall_s: float = math.nan


@dataclass(frozen=True)
class Outcome(RunResult):
    """What running a job gave (:class:`RunResult`), on its way from the worker to the
    results folder (which keeps it as a :class:`~pathbench.results.records.Record`), with
    its trace.

    Attributes
    ----------
    trace : dict or None
        Trace columns (NumPy arrays), None if none is carried (not kept, written by the
        worker, or no run).
    trace_written : bool
        The worker wrote the trace file itself.
    """

    trace: dict[str, np.ndarray] | None = None
    trace_written: bool = False

    @property
    def has_trace(self) -> bool:
        """Whether the run's trace is kept (carried here or written by the worker)."""
        return self.trace is not None or self.trace_written

    def replace(self, **changes: Any) -> Outcome:
        """A copy with ``changes``."""
        return dataclasses.replace(self, **changes)


def execute(job: Job) -> Outcome:
    """Run one job; never raises (an exception becomes a ``failed`` outcome)."""
    from pathbench.sim.loop import simulate

    t0 = time.perf_counter()
    try:
        res = simulate(job.run_spec())
        trace = {
            k: (v if k in FLOAT64_COLUMNS else v.astype(np.float32))
            for k, v in res.trace.columns.items()
        }
        return Outcome(
            id=job.job_id,
            status=res.status,
            reason=res.reason,
            metrics={k: float(v) for k, v in res.metrics.items()},
            steps=res.steps,
            wall_s=time.perf_counter() - t0,
            trace=trace,
        )
    except Exception as exc:  # isolation: any error in a job becomes its record …
        if is_machine_fault(exc):  # … but the machine's (a full disk): that stops the run
            raise
        return failed(
            job, f"{type(exc).__name__}: {exc}", traceback.format_exc(), time.perf_counter() - t0
        )


#: distinct controller settings built by :func:`prepare` (beyond, workers build their own)
PREPARE_MAX = 64


def prepare(jobs: list[Job]) -> None:
    """Build, in this process and before dispatch, what the jobs' controllers share.

    The first job of each distinct tracker setting (up to :data:`PREPARE_MAX`) builds its
    tracker and, with the EKF, its filter: a solver that compiles to C is compiled here,
    once, into the per-user cache (:mod:`pathbench.core.codegen`), so that workers load it
    instead of compiling it side by side, and a missing compiler is reported once, by
    this process (workers stay silent). Errors are left to the jobs themselves.
    """
    seen: set[str] = set()
    ekf = False
    for job in jobs:
        key = canonical_json(job.spec.get("tracker"))
        if key in seen or "course" not in job.spec:
            continue
        seen.add(key)
        try:
            spec = job.run_spec()
            spec.controllers()
            if spec.sensors is not None and not ekf:
                from pathbench.control.ekf_fused import filter_step

                filter_step()  # built (and compiled) once, here
                ekf = True
        except Exception:  # the job records its own error
            continue
        if len(seen) >= PREPARE_MAX:
            break


def failed(
    job: Job, reason: str, error: str | None, wall_s: float = math.nan, status: str = "failed"
) -> Outcome:
    """The outcome of a job that produced no result (exception, dead worker, timeout):
    every metric NaN."""
    from pathbench.sim.metrics import METRICS

    return Outcome(
        id=job.job_id,
        status=status,
        reason=reason,
        error=error,
        metrics={name: math.nan for name in METRICS.names()},
        wall_s=wall_s,
    )
