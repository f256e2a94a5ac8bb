"""One job: a fully resolved, hashable run specification, and its execution.

A :class:`Job` holds everything needed to run one closed loop — the course
geometry parameters, the nominal vehicle, the plant, the controllers with all
their parameters, the simulation settings, noise and seed — as plain JSON-able
values, so a worker on another machine needs no files. Its :attr:`Job.job_id` is
a short hash of that canonical JSON plus the pathbench version: the same job has
the same id on every machine, whatever the worker count.

:func:`execute` runs a job and never raises: an exception becomes a ``failed``
outcome with its traceback text.
"""

from __future__ import annotations

import hashlib
import json
import math
import time
import traceback
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pathbench import __version__

# trace columns kept in float64 in files (positions and times); the rest go float32
FLOAT64_COLUMNS = ("t", "s", "dist", "x", "y")


def canonical_json(obj: Any) -> str:
    """Deterministic JSON: sorted keys, no whitespace, floats as repr."""
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=True)


@dataclass(frozen=True)
class Job:
    """A fully resolved job.

    Attributes
    ----------
    spec : dict
        ``course`` (name, kind, params), ``speed_kmh``, ``tracker`` (name,
        params), ``speed_controller`` (name, params), ``vehicle`` (nominal
        :class:`~pathbench.vehicle.params.VehicleParams` fields), ``plant``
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

    @property
    def canonical(self) -> str:
        """Canonical JSON of the spec and the pathbench version."""
        return canonical_json({"pathbench": __version__, "spec": self.spec})

    @property
    def job_id(self) -> str:
        """12 hex digits of SHA-256 over :attr:`canonical`."""
        return hashlib.sha256(self.canonical.encode()).hexdigest()[:12]

    @property
    def rng_seed(self) -> int:
        """The job's random seed, derived from its spec (not from order or worker)."""
        return int(hashlib.sha256(self.canonical.encode()).hexdigest()[12:28], 16)

    def __hash__(self) -> int:
        return hash(self.canonical)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Job) and self.canonical == other.canonical


def build_components(job: Job) -> tuple[Any, ...]:
    """(course, vehicle, plant, tracker, speed controller, settings, noise, sensors, road)
    of a job (``sensors`` and ``road`` may be None)."""
    from pathbench import speed as _speed  # noqa: F401  (registration)
    from pathbench import trackers as _trackers  # noqa: F401
    from pathbench.courses import build_course
    from pathbench.noise import NoiseSpec
    from pathbench.sim import SimSettings
    from pathbench.speed.base import SPEED_CONTROLLERS
    from pathbench.trackers.base import TRACKERS
    from pathbench.vehicle.params import VehicleParams

    sp = job.spec
    c = sp["course"]
    course = build_course(c["kind"], c["params"], name=c["name"])
    vehicle = VehicleParams(**sp["vehicle"])
    plant = VehicleParams(**sp["plant"])
    settings = SimSettings(**sp["sim"])
    dt_ctrl = settings.steps_per_control * settings.dt
    tcls = TRACKERS.get(sp["tracker"]["name"])
    tracker = tcls(tcls.Params(**sp["tracker"]["params"]), vehicle, dt_ctrl)
    scls = SPEED_CONTROLLERS.get(sp["speed_controller"]["name"])
    speed = scls(scls.Params(**sp["speed_controller"]["params"]), vehicle)
    noise = NoiseSpec(**sp["noise"])
    sensors = road = None
    if sp.get("sensors") is not None:
        from pathbench.sensors import SensorSpec

        sensors = SensorSpec(**sp["sensors"])
    if sp.get("road") is not None:
        from pathbench.road import RoadSpec

        road = RoadSpec(**sp["road"])
    return course, vehicle, plant, tracker, speed, settings, noise, sensors, road


def reference(job: Job) -> Any:
    """The job's reference speed: a float [m/s] or a profile ``v_ref(t)``."""
    v = float(job.spec["speed_kmh"]) / 3.6
    prof = job.spec.get("speed_profile")
    if not prof or prof["name"] == "constant":
        return v
    from pathbench.speed.profiles import make_profile

    return make_profile(prof["name"], prof["params"], v)


def execute(job: Job) -> dict[str, Any]:
    """Run one job; never raises.

    Returns
    -------
    dict
        ``id``, ``status`` (ok | diverged | timeout | failed), ``reason``,
        ``error`` (traceback text or None), ``metrics`` (dict), ``steps``,
        ``wall_s`` and ``trace`` (dict of NumPy arrays, or None if it failed).
    """
    from pathbench.sim import simulate

    t0 = time.perf_counter()
    try:
        course, vehicle, plant, tracker, speed, settings, noise, sensors, road = build_components(
            job
        )
        res = simulate(
            course,
            vehicle,
            tracker,
            speed,
            reference(job),
            settings,
            plant=plant,
            noise=noise,
            seed=job.rng_seed,
            sensors=sensors,
            road=road,
        )
        trace = {
            k: (v if k in FLOAT64_COLUMNS else v.astype(np.float32))
            for k, v in res.trace.columns.items()
        }
        return {
            "id": job.job_id,
            "status": res.status,
            "reason": res.reason,
            "error": None,
            "metrics": {k: float(v) for k, v in res.metrics.items()},
            "steps": res.steps,
            "wall_s": time.perf_counter() - t0,
            "trace": trace,
        }
    except Exception as exc:  # isolation: any error in a job becomes its record
        return failed(
            job, f"{type(exc).__name__}: {exc}", traceback.format_exc(), time.perf_counter() - t0
        )


def failed(
    job: Job, reason: str, error: str | None, wall_s: float = math.nan, status: str = "failed"
) -> dict[str, Any]:
    """An outcome for a job that produced no result (exception, dead worker, timeout)."""
    from pathbench.metrics import METRICS

    return {
        "id": job.job_id,
        "status": status,
        "reason": reason,
        "error": error,
        "metrics": {name: math.nan for name in METRICS.names()},
        "steps": 0,
        "wall_s": wall_s,
        "trace": None,
    }
