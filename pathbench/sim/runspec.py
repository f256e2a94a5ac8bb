"""One run, fully resolved: :class:`RunSpec`.

Every way to run the closed loop goes through a :class:`RunSpec` and
:func:`pathbench.sim.loop.simulate`: a campaign job (:meth:`RunSpec.from_job`),
``pathbench simulate``, ``demo``, ``identify``'s check on the simulator, and the
tests (:meth:`RunSpec.create`). Construction validates the rules that tie the
parts together, each defined once where its topic lives and only *called* here:

* what the controllers see (:func:`pathbench.control.estimation.estimator_rule`: sensors
  only with the EKF, white noise never with it);
* every sensor rate a whole number of simulation steps
  (:meth:`pathbench.control.estimation.SensorSpec.periods`);
* a reference speed the simulated car can reach
  (:meth:`pathbench.model.vehicle.params.VehicleParams.check_speed`).

Its canonical form (:meth:`RunSpec.to_job_spec`) is the JSON-able job spec of a
campaign, so a run built by hand and the same run expanded from a campaign have the
same :attr:`job_id` and the same random seed, and give the same numbers.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

from pathbench.control.estimation import SensorSpec, estimator_rule
from pathbench.core import jsonio
from pathbench.core.config import ParamError, build
from pathbench.core.errors import ConfigError
from pathbench.model.courses import Course, build_course, course_spec, load_course
from pathbench.model.disturbances import RoadSpec
from pathbench.model.noise import NoiseSpec
from pathbench.model.vehicle.params import VehicleParams
from pathbench.sim.settings import SimSettings


def canonical_json(obj: Any) -> str:
    """Deterministic strict JSON: sorted keys, no whitespace, floats as repr, NaN as null
    (:func:`pathbench.core.jsonio.dumps`)."""
    return jsonio.dumps(obj, compact=True)


def _digest(spec: Mapping[str, Any]) -> str:
    from pathbench import __version__

    text = canonical_json({"pathbench": __version__, "spec": spec})
    return hashlib.sha256(text.encode()).hexdigest()


def spec_id(spec: Mapping[str, Any]) -> str:
    """12 hex digits of SHA-256 over the canonical JSON of ``spec`` and the version."""
    return _digest(spec)[:12]


def spec_seed(spec: Mapping[str, Any]) -> int:
    """The random seed of a spec: 64 further bits of the same digest (not order, not worker)."""
    return int(_digest(spec)[12:28], 16)


def uses_random_numbers(spec: Mapping[str, Any]) -> bool:
    """Whether a job spec draws random numbers (observation noise, sensors, gusts or bumps)."""
    noise = spec.get("noise") or {}
    road = spec.get("road") or {}
    return bool(
        any(noise.values())
        or spec.get("sensors") is not None
        or road.get("gust_std_n")
        or road.get("bump_force_std_n")
    )


def _typed(cls: type, value: Any, prefix: str) -> Any:
    """``value`` as a ``cls`` instance: kept if it is one, else built from a mapping."""
    return value if isinstance(value, cls) else build(cls, value or {}, prefix=prefix)


class _Plain:
    """The plain-data form of the immutable parts of runs (settings, parameters, courses),
    made once per object: a campaign's groups share one object among thousands of jobs, so
    each is serialized once, not once per job. Keyed by identity, holding the object (so an
    id is never reused while it is cached); bounded."""

    def __init__(self, size: int = 256) -> None:
        self._size = size
        self._memo: dict[int, tuple[Any, Any]] = {}

    def __call__(self, obj: Any, make: Callable[[Any], Any]) -> Any:
        hit = self._memo.get(id(obj))
        if hit is not None and hit[0] is obj:
            return hit[1]
        if len(self._memo) >= self._size:
            self._memo.clear()
        out = make(obj)
        self._memo[id(obj)] = (obj, out)
        return out


_plain = _Plain()


def _fields(obj: Any) -> dict[str, Any]:
    """``dataclasses.asdict`` of an immutable part, made once per object and shared by the
    specs of the runs that hold it (a spec is read, never changed in place)."""
    return _plain(obj, dataclasses.asdict)


@functools.lru_cache(maxsize=16)
def _course(spec_json: str) -> Course:
    """A job's course from its canonical JSON, built once per process: a worker that runs
    many jobs on one course builds it once (a :class:`Course` and its path are immutable)."""
    c = json.loads(spec_json)
    return build_course(c["kind"], c["params"], name=c["name"])


@dataclass(frozen=True, eq=False)
class RunSpec:
    """Everything one closed-loop run needs (SI units inside; ``speed_kmh`` at the edge).

    Attributes
    ----------
    course : Course
        The reference path.
    vehicle : VehicleParams
        The nominal vehicle: the controllers are designed on it.
    tracker : str
        Registered lateral tracker name.
    tracker_params : dataclass
        The tracker's ``Params``.
    speed_kmh : float
        Reference speed [km/h] (the level of ``profile``, if any).
    speed_controller : str
        Registered speed controller name.
    speed_params : dataclass
        Its ``Params``.
    plant : VehicleParams or None
        The simulated car, if it differs from ``vehicle`` (model mismatch).
    sim : SimSettings
        Integration, control rate, start, termination.
    noise : NoiseSpec
        White observation noise on the true state (estimator ``truth`` only).
    sensors : SensorSpec or None
        The EKF's sensors; None = the controllers see the truth (plus ``noise``).
    road : RoadSpec or None
        Road disturbances, None if none.
    profile : dict or None
        ``{"name": …, "params": {…}}`` of a speed profile around ``speed_kmh``.
    seed : int
        The user-facing seed (a campaign's ``seeds`` axis); the random streams use
        :attr:`rng_seed`, derived from the whole spec.
    """

    course: Course
    vehicle: VehicleParams
    tracker: str
    tracker_params: Any
    speed_kmh: float
    speed_controller: str = "pid"
    speed_params: Any = None
    plant: VehicleParams | None = None
    sim: SimSettings = field(default_factory=SimSettings)
    noise: NoiseSpec = field(default_factory=NoiseSpec)
    sensors: SensorSpec | None = None
    road: RoadSpec | None = None
    profile: dict[str, Any] | None = None
    seed: int = 0
    _spec: dict[str, Any] | None = field(default=None, init=False, repr=False)

    def __post_init__(self) -> None:
        from pathbench.control.speed import SPEED_CONTROLLERS
        from pathbench.control.trackers import TRACKERS

        tcls = TRACKERS.get(self.tracker)
        if not isinstance(self.tracker_params, tcls.Params):
            raise TypeError(f"tracker_params must be {tcls.__name__}.Params")
        scls = SPEED_CONTROLLERS.get(self.speed_controller)
        if self.speed_params is None:
            object.__setattr__(self, "speed_params", scls.Params())
        elif not isinstance(self.speed_params, scls.Params):
            raise TypeError(f"speed_params must be {scls.__name__}.Params")
        estimator = "ekf" if self.sensors is not None else "truth"
        broken = estimator_rule([estimator], self.sensors is not None, self.noise.active)
        if broken is not None:
            key, message, hint = broken
            raise ConfigError(message, key=key, hint=hint)
        if self.sensors is not None:
            try:
                self.sensors.periods(self.sim.dt)
            except ParamError as exc:
                raise ConfigError(exc.message, key=f"sensors.{exc.field}") from None
        why = self.car.check_speed(self.speed_kmh / 3.6)
        if why is not None:
            raise ConfigError(why, key="speed_kmh")
        if self.sim.commonroad and self.road is not None and self.road.active:
            raise ConfigError(
                f"road disturbances act on pathbench's own models, not on {self.sim.model}",
                key="road",
                hint="drop the road section, or simulate with model: dynamic",
            )

    # ----------------------------------------------------------------- construction
    @classmethod
    def create(
        cls,
        *,
        course: str | Course,
        speed_kmh: float,
        tracker: str,
        tracker_params: Any = None,
        vehicle: str | VehicleParams = "e2o",
        speed_controller: str = "pid",
        speed_params: Any = None,
        plant: VehicleParams | None = None,
        sim: Any = None,
        estimator: str = "truth",
        sensors: Any = None,
        noise: Any = None,
        road: Any = None,
        profile: tuple[str, Mapping[str, Any]] | None = None,
        seed: int = 0,
    ) -> RunSpec:
        """A run from names and mappings (or already-built objects) — the command line's,
        the demo's and the tests' way in.

        Each mapping is checked like the same section of a campaign (unknown keys with
        a did-you-mean, types, ranges); ``sensors`` is read only with ``estimator="ekf"``.

        Raises
        ------
        ConfigError
            Bad names, values, or a rule between the parts (see the module docstring).

        Examples
        --------
        Stanley on the straight at 20 km/h, started 0.5 m left of it; the id is the one
        the same job has in a campaign, on any machine:

        >>> from pathbench.sim.runspec import RunSpec
        >>> spec = RunSpec.create(course="straight", speed_kmh=20, tracker="stanley",
        ...                       sim={"initial_offset": 0.5})
        >>> spec.job_id
        'bb34cd5e25b7'
        """
        from pathbench.control.speed import SPEED_CONTROLLERS
        from pathbench.control.trackers import TRACKERS
        from pathbench.model.vehicle_files import load_vehicle

        broken = estimator_rule([estimator], bool(sensors), False)
        if broken is not None:
            key, message, hint = broken
            raise ConfigError(message, key=key, hint=hint)
        veh = vehicle if isinstance(vehicle, VehicleParams) else load_vehicle(vehicle)
        tcls = TRACKERS.get(tracker)
        scls = SPEED_CONTROLLERS.get(speed_controller)
        prof = None
        if profile is not None:
            from pathbench.control.speed.profiles import PROFILES

            pname, pvals = profile
            pcls = PROFILES.get(pname)
            pparams = _typed(pcls.Params, pvals, f"speed_profile.{pname}")
            prof = {"name": pname, "params": dataclasses.asdict(pparams)}
        return cls(
            course=load_course(course),
            vehicle=veh,
            tracker=tracker,
            tracker_params=_typed(tcls.Params, tracker_params, f"trackers.{tracker}"),
            speed_kmh=float(speed_kmh),
            speed_controller=speed_controller,
            speed_params=_typed(scls.Params, speed_params, f"speed_controller.{speed_controller}"),
            plant=plant,
            sim=_typed(SimSettings, sim, "sim"),
            noise=_typed(NoiseSpec, noise, "noise"),
            sensors=_typed(SensorSpec, sensors, "sensors") if estimator == "ekf" else None,
            road=_typed(RoadSpec, road, "road"),
            profile=prof,
            seed=int(seed),
        )

    @classmethod
    def from_job(cls, spec: Mapping[str, Any]) -> RunSpec:
        """The run of a campaign job's JSON spec (see :class:`pathbench.campaign.job.Job`)."""
        from pathbench.control.speed import SPEED_CONTROLLERS
        from pathbench.control.trackers import TRACKERS

        c = spec["course"]
        tcls = TRACKERS.get(spec["tracker"]["name"])
        scls = SPEED_CONTROLLERS.get(spec["speed_controller"]["name"])
        vehicle = VehicleParams(**spec["vehicle"])
        plant = VehicleParams(**spec["plant"])
        return cls(
            course=_course(canonical_json(c)),
            vehicle=vehicle,
            tracker=spec["tracker"]["name"],
            tracker_params=tcls.Params(**spec["tracker"]["params"]),
            speed_kmh=float(spec["speed_kmh"]),
            speed_controller=spec["speed_controller"]["name"],
            speed_params=scls.Params(**spec["speed_controller"]["params"]),
            plant=None if plant == vehicle else plant,
            sim=SimSettings(**spec["sim"]),
            noise=NoiseSpec(**spec["noise"]),
            sensors=SensorSpec(**spec["sensors"]) if spec.get("sensors") is not None else None,
            road=RoadSpec(**spec["road"]) if spec.get("road") is not None else None,
            profile=spec.get("speed_profile"),
            seed=int(spec.get("seed", 0)),
        )

    # ----------------------------------------------------------------- canonical form
    def to_job_spec(self) -> dict[str, Any]:
        """The canonical form of this run: the JSON-able job spec a campaign's job carries
        and a worker receives, and the only place it is written.

        ``speed_profile``, ``sensors`` and ``road`` appear only when used (so that the ids
        of jobs from before they existed did not change), and ``seed`` is 0 unless the run
        :attr:`draws_random_numbers` (a campaign's seed sweep collapses onto seed 0).
        Made once per RunSpec; each call returns a new top-level dict.
        """
        if self._spec is None:
            object.__setattr__(self, "_spec", self._serialize())
        return dict(self._spec)  # type: ignore[arg-type]

    def _serialize(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "course": _plain(self.course, course_spec),
            "speed_kmh": float(self.speed_kmh),
            "tracker": {"name": self.tracker, "params": _fields(self.tracker_params)},
            "speed_controller": {
                "name": self.speed_controller,
                "params": _fields(self.speed_params),
            },
            "vehicle": _fields(self.vehicle),
            "plant": _fields(self.car),
            "sim": _plain(self.sim, SimSettings.to_spec),
            "noise": _fields(self.noise),
        }
        if self.profile is not None:
            out["speed_profile"] = self.profile
        if self.sensors is not None:
            out["sensors"] = _fields(self.sensors)
        if self.road is not None and self.road.active:
            out["road"] = _plain(self.road, RoadSpec.to_spec)
        out["seed"] = self.seed if uses_random_numbers(out) else 0
        return out

    @property
    def job_id(self) -> str:
        """The id a campaign gives this run (12 hex digits)."""
        return spec_id(self.to_job_spec())

    @property
    def draws_random_numbers(self) -> bool:
        """Whether this run draws random numbers (:func:`uses_random_numbers`: the rule that
        also decides whether a campaign's seeds multiply a job)."""
        return uses_random_numbers(self.to_job_spec())

    @property
    def rng_seed(self) -> int:
        """Seed of the random streams, derived from the whole spec (as for a job)."""
        return spec_seed(self.to_job_spec())

    def __eq__(self, other: object) -> bool:
        return isinstance(other, RunSpec) and self.to_job_spec() == other.to_job_spec()

    __hash__ = None  # type: ignore[assignment]

    # ----------------------------------------------------------------- parts
    @property
    def car(self) -> VehicleParams:
        """The simulated car (``plant``, else the nominal ``vehicle``)."""
        return self.plant or self.vehicle

    @property
    def dt_control(self) -> float:
        """Control period [s]."""
        return self.sim.steps_per_control * self.sim.dt

    def controllers(self) -> tuple[Any, Any]:
        """New (tracker, speed controller), designed on the nominal vehicle."""
        from pathbench.control.speed import SPEED_CONTROLLERS
        from pathbench.control.trackers import TRACKERS

        tracker = TRACKERS.get(self.tracker)(self.tracker_params, self.vehicle, self.dt_control)
        speed = SPEED_CONTROLLERS.get(self.speed_controller)(self.speed_params, self.vehicle)
        return tracker, speed

    def reference(self) -> float | Callable[[float], float]:
        """Reference speed: a constant [m/s] or a profile ``v_ref(t)``."""
        v = self.speed_kmh / 3.6
        if not self.profile or self.profile["name"] == "constant":
            return v
        from pathbench.control.speed.profiles import make_profile

        return make_profile(self.profile["name"], self.profile["params"], v, self.course.path)
