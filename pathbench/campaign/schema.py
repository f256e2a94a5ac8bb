"""Campaigns: YAML files that expand into jobs.

A campaign names courses × speeds × trackers (with gain sweeps) × speed
controllers × vehicle, plant, simulation and noise variants × seeds. Loading
checks every key and value and remembers its line, so every mistake is reported
as ``file:line: key.path: message (suggestion)``. Expansion is deterministic
(the nesting order below) and collapses duplicate jobs.

Schema (``pathbench validate FILE`` shows the result)::

    name: paper                     # default: the file name
    description: ...
    include: base.yaml              # shared defaults (this file wins; sim, noise, plant,
                                    # sensors, road, speed_controller and vehicle
                                    # mappings merge key by key)
    plugins: [my_trackers.py]       # extra components (see pathbench.core.plugins)
    vehicle: e2o                    # preset or file, or a mapping:
    # vehicle: {name: e2o, mass_delta_kg: 180, mu: 0.8}   (nominal = plant)
    plant: {mass_delta_kg: [0, 180]}    # the simulated car only (controllers keep the nominal);
                                    # any vehicle field, mass_delta_kg, cornering_stiffness_scale,
                                    # iz_scale, extra_steer_delay (s, added latency)
    sim: {dt: 0.01, control_hz: 50, max_time_s: 300, divergence_cte: 5.0,
          initial_offset: 0.0, initial_heading_deg: 0.0, start: rolling, model: dynamic}
                                    # a run that starts on the path (offset and heading 0)
                                    # is a *tracking* run, any other a *recovery* run: the
                                    # column ``scenario``; sweep both, e.g.
                                    # initial_offset: [0, 0.5], to get both scenarios
    courses: [straight, circle, courses/my.csv, {kind: circle, radius: [15, 25]}]
    speeds_kmh: [10, 20, 35]
    trackers:
      pure_pursuit: {k: [0.1, 0.3, 0.5], d: 2.0}
      stanley: {k: {linspace: [1, 5, 3]}}
    speed_controller: pid           # or {pid: {kp: 0.5}, adaptive_pid: {...}}
    speed_profile: {step: {v0_kmh: 0, t_step: 1}}   # constant (default), step, trapezium,
                                    # square, sine; around each of speeds_kmh
    noise: {position_std: 0.0}      # white noise on the true state the controllers see
    estimator: ekf                  # truth (default) | ekf, or a sweep [truth, ekf]
    sensors: {gyro_bias: 3e-4, gnss_hz: [0, 1]}   # the EKF's sensors (control/estimation.py)
    road: {bank_deg: 2, wind_force_n: 300, gust_std_n: 100, bump_force_std_n: 150}
    seeds: 1                        # a count (0..n-1) or a list of integers; only jobs
                                    # that draw random numbers (noise, sensors, gusts,
                                    # bumps) are multiplied, the rest collapse onto seed 0
    job_timeout_s: 120              # wall-clock limit of one job
    traces: all                     # which runs keep their trace: all | failed | none |
                                    # {sample: N}; default all up to 1000 jobs, else
                                    # {sample: 100} (pathbench.campaign.trace_policy)

Any scalar parameter may be swept (see :mod:`pathbench.core.sweeps`). Every section is
a typed dataclass built by :func:`pathbench.core.config.build` (the components' ``Params``,
:class:`~pathbench.sim.settings.SimSettings`, :class:`~pathbench.model.noise.NoiseSpec`,
:class:`~pathbench.control.estimation.SensorSpec`, :class:`~pathbench.model.disturbances.RoadSpec`,
:class:`~pathbench.model.vehicle.params.VehicleParams`); :data:`SECTIONS` says which.

Nesting order of the expansion (outermost first): course, speed, tracker,
tracker gains (in key order), speed controller, its gains, speed profile, vehicle
variants, plant variants, sim variants, noise variants, estimator and sensor
variants, road variants, seed.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path as FsPath
from typing import Any, NamedTuple

from pathbench.campaign import trace_policy
from pathbench.campaign.files import campaign_file, load_with_includes, located, plain
from pathbench.campaign.job import Job
from pathbench.campaign.joblist import AxisValues, Chain, Entry, Variants, expand, job_ids
from pathbench.campaign.trace_policy import TracePolicy
from pathbench.campaign.vehicles import vehicle_group
from pathbench.core import yamlio
from pathbench.core.config import ParamError, build, field_unit, radians_from_degrees
from pathbench.core.errors import ConfigError
from pathbench.core.plugins import PluginSource, load_plugin, read_plugin
from pathbench.core.registry import suggest
from pathbench.core.sweeps import axes_of, combos, sweep_values
from pathbench.core.yamlio import LocatedDict, LocatedList, error, where
from pathbench.model.disturbances import RoadSpec
from pathbench.model.noise import NoiseSpec
from pathbench.sim.runspec import canonical_json
from pathbench.sim.settings import SimSettings

TOP_KEYS = (
    "name", "description", "include", "plugins", "vehicle", "plant", "sim", "courses",
    "speeds_kmh", "trackers", "speed_controller", "speed_profile", "noise", "estimator",
    "sensors", "road", "seeds", "job_timeout_s", "claims", "traces",
)  # fmt: skip
SIM_DEG_KEYS = {"initial_heading_deg": "initial_heading"}
ROAD_DEG_KEYS = {"bank_deg": "bank"}

Group = Sequence[Entry]  # a section's entries (axes, spec part): a list, or built on demand


class SettingsSection(NamedTuple):
    """A section that is one settings dataclass, every field sweepable: ``deg_keys`` are
    the degree-valued names the campaign uses for radian fields, ``unknown`` names an
    unknown key, and the settings enter the job spec only if ``keep`` (a property) holds."""

    cls: type
    deg_keys: dict[str, str] = {}
    unknown: str = "unknown parameter"
    keep: str | None = None


#: the sections that are one settings dataclass each
SECTIONS = {
    "sim": SettingsSection(SimSettings, SIM_DEG_KEYS, "unknown setting"),
    "noise": SettingsSection(NoiseSpec),
    "road": SettingsSection(RoadSpec, ROAD_DEG_KEYS, "unknown disturbance", keep="active"),
}


# --------------------------------------------------------------------------- campaign
@dataclass(frozen=True)
class Campaign:
    """A loaded, validated and expanded campaign.

    Attributes
    ----------
    name, description : str
    source : str | None
        The campaign file.
    jobs : sequence of Job
        Expanded jobs in deterministic order, duplicates removed: a
        :class:`~pathbench.campaign.joblist.JobList`, which builds each job when it is asked for
        (its ``ids`` need no job built).
    axes : dict[str, tuple]
        Distinct values of every axis (for display).
    units : dict[str, str]
        Unit of every axis column.
    job_timeout_s : float
        Wall-clock limit of one job [s].
    plugins : tuple
        Plugin sources to load in workers.
    resolved : dict
        The campaign as run (includes merged), as plain data.
    duplicates : int
        Jobs that collapsed onto an earlier identical one.
    traces : TracePolicy
        Which runs keep their trace (:mod:`pathbench.campaign.trace_policy`).
    """

    name: str
    description: str
    source: str | None
    jobs: Sequence[Job]
    axes: dict[str, tuple[Any, ...]]
    units: dict[str, str]
    job_timeout_s: float
    plugins: tuple[PluginSource, ...]
    resolved: dict[str, Any]
    duplicates: int = 0
    traces: TracePolicy = TracePolicy()

    @property
    def campaign_hash(self) -> str:
        """Hash of the name and the ordered job ids (what the campaign *does*)."""
        ids = list(job_ids(self.jobs))
        return hashlib.sha256(
            canonical_json({"name": self.name, "jobs": ids}).encode()
        ).hexdigest()[:16]

    def __len__(self) -> int:
        return len(self.jobs)


def load_campaign(path: str | FsPath) -> Campaign:
    """Load, validate and expand a campaign file, or a built-in campaign by name
    (:func:`~pathbench.campaign.files.campaign_file`: a file of that name wins).

    Raises
    ------
    ConfigError
        Any mistake, with file, line and key.
    """
    file = campaign_file(path)
    return _build(load_with_includes(file), str(file))


def loads_campaign(text: str, file: str = "<string>") -> Campaign:
    """Like :func:`load_campaign` from YAML text (includes resolve against the cwd)."""
    raw = yamlio.loads(text, file=file)
    if not isinstance(raw, dict):
        raise error("a campaign must be a mapping", file=file, line=1)
    return _build(raw, file)


def build_campaign(raw: LocatedDict, file: str) -> Campaign:
    """Validate and expand a loaded campaign mapping (what :func:`load_campaign` does
    after reading the file; a study builds its train and test campaigns with it)."""
    return _build(raw, file)


def _build(raw: LocatedDict, file: str) -> Campaign:
    if "study" in raw:
        raise error("this is a study file (it has a study section): run it with "
                    "`pathbench study FILE`", raw, "study", key="study")  # fmt: skip
    for key in raw:
        if key not in TOP_KEYS:
            raise error("unknown key", raw, key, key=str(key), hint=suggest(str(key), TOP_KEYS))
    for need in ("courses", "speeds_kmh", "trackers"):
        if need not in raw:
            raise error(f"missing required key '{need}'", file=raw.file or file, line=1)
    src_dir = FsPath(file).parent if file and not file.startswith("<") else FsPath.cwd()
    name = raw.get("name", FsPath(file).stem if file else "campaign")
    if not isinstance(name, str) or not name.strip() or "/" in name:
        raise error("expected a plain name (no '/')", raw, "name", key="name")
    description = raw.get("description", "")
    if not isinstance(description, str):
        raise error("expected a string", raw, "description", key="description")
    plugins = _plugins(raw, src_dir)  # first: they may register what the sections name
    timeout = raw.get("job_timeout_s", 120.0)
    if isinstance(timeout, bool) or not isinstance(timeout, int | float) or not timeout > 0:
        raise error(f"expected a number of seconds > 0, got {timeout!r}", raw, "job_timeout_s",
                    key="job_timeout_s")  # fmt: skip
    try:
        traces = trace_policy.parse(raw.get("traces"))
    except ConfigError as exc:
        file_, line_ = where(raw, "traces")
        raise exc.located(file=file_, line=line_) from None
    units: dict[str, str] = {"speed_kmh": "km/h"}
    groups = [_courses(raw, src_dir), _speeds(raw)]
    groups += [_components(raw, key, units) for key in COMPONENTS if key in raw or key in DEFAULT]
    groups.append(vehicle_group(raw, src_dir, units))
    groups += [_settings(raw, key, units) for key in ("sim", "noise")]
    groups += [_estimators(raw, units), _settings(raw, "road", units), _seeds(raw)]
    top_speeds: dict[int, float] = {}  # id of a plant dict (shared by its jobs) → top speed

    def check(spec: dict[str, Any]) -> None:
        _check_top_speed(spec, top_speeds, raw)
        if "sensors" in spec:
            _check_rates(spec, raw)

    jobs, dup, axes = expand(groups, check)
    return Campaign(name, description, file, jobs, axes, units,
                    float(timeout), tuple(plugins), plain(raw), dup, traces)  # fmt: skip


def axis_values(jobs: Sequence[Job]) -> dict[str, tuple[Any, ...]]:
    """The distinct values of every axis of ``jobs``, in order of appearance."""
    values = AxisValues()
    for j in jobs:
        values.add(j.axes)
    return values.result()


def _plugins(raw: LocatedDict, src_dir: FsPath) -> list[PluginSource]:
    pl = raw.get("plugins", [])
    if not isinstance(pl, list) or not all(isinstance(p, str) for p in pl):
        raise error("expected a list of plugin files or module names", raw, "plugins",
                    key="plugins")  # fmt: skip
    out = []
    for i, p in enumerate(pl):
        try:
            plug = read_plugin(p, src_dir)
            load_plugin(plug)
        except ConfigError as exc:
            f, ln = yamlio.where(pl, i)
            raise exc.located(file=f, line=ln, prefix=f"plugins[{i}]") from None
        out.append(plug)
    return out


def referenced(exc: ConfigError, node: Any, name: Any, key: str, prefix: str | None) -> ConfigError:
    """Locate an error met while reading a file the campaign names at ``node[name]``.

    An error about the referenced file as a whole (not found, unreadable: it has a file
    but no line) is reported at the campaign's line, naming that file:
    ``x.yaml:4: courses[2]: courses/gone.yaml: file not found``. An error at a line of
    the referenced file stays there, where the fix is; other errors get ``prefix``.
    """
    file, line = yamlio.where(node, name)
    if exc.file and exc.file != file and exc.line is None:
        return error(f"{exc.file}: {exc.message}", node, name, key=exc.key or key, hint=exc.hint)
    return exc.located(file=file, line=line, prefix=prefix)


# --------------------------------------------------------------------------- sections
def _courses(raw: LocatedDict, src_dir: FsPath) -> Group:
    from pathbench.model.courses import COURSES, build_course, course_spec, load_course

    node = raw["courses"]
    items = node if isinstance(node, list) else [node]
    if not items:
        raise error("empty list: give at least one course", raw, "courses", key="courses")
    out: Group = []
    for i, item in enumerate(items):
        key = f"courses[{i}]" if isinstance(node, list) else "courses"
        at, at_name = (node, i) if isinstance(node, LocatedList) else (raw, "courses")
        if isinstance(item, str):
            cand = src_dir / item
            is_file = (item.endswith((".yaml", ".yml", ".csv")) or "/" in item) and cand.is_file()
            try:
                courses = [load_course(str(cand) if is_file else item)]
            except ConfigError as exc:
                raise referenced(exc, at, at_name, key, None if exc.file else key) from None
        elif isinstance(item, dict):
            kind = item.get("kind")
            if kind is None:
                raise error("a course mapping needs 'kind'", at, at_name, key=key)
            if kind not in COURSES:
                raise error(f"unknown course kind '{kind}'", item, "kind", key=f"{key}.kind",
                            hint=suggest(str(kind), COURSES.names()))  # fmt: skip
            cname = item.get("name")
            params = located(item, {k: v for k, v in item.items() if k not in ("kind", "name")})
            courses = []
            for combo in combos(axes_of(params, key)):
                label = cname or kind
                if not cname and combo:
                    label = f"{kind}(" + ",".join(f"{k}={v}" for k, v in combo.items()) + ")"
                try:
                    courses.append(
                        build_course(str(kind), located(item, combo), name=label, prefix=key)
                    )
                except ConfigError as exc:
                    prefix = None if exc.key else f"{key}.kind"
                    raise referenced(exc, at, at_name, key, prefix) from None
        else:
            raise error(f"expected a course name, file or mapping, got {item!r}", at, at_name,
                        key=key)  # fmt: skip
        out += [({"course": c.name}, {"course": course_spec(c)}) for c in courses]
    return out


def _speeds(raw: LocatedDict) -> Group:
    node = raw["speeds_kmh"]
    out: Group = []
    for i, v in enumerate(sweep_values(node, "speeds_kmh", raw, "speeds_kmh")):
        at, at_name = (node, i) if isinstance(node, LocatedList) else (raw, "speeds_kmh")
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            raise error(f"expected a speed in km/h, got {v!r}", at, at_name, key="speeds_kmh")
        if not v > 0:
            raise error(f"speeds must be > 0 km/h, got {v:g}", at, at_name, key="speeds_kmh")
        out.append(({"speed_kmh": float(v)}, {"speed_kmh": float(v)}))
    return out


#: the sections that name registered components: key → (registry, axis, column prefix)
COMPONENTS = {
    "trackers": ("pathbench.control.trackers.TRACKERS", "tracker", "tracker"),
    "speed_controller": ("pathbench.control.speed.SPEED_CONTROLLERS", "speed_controller", "speed"),
    "speed_profile": ("pathbench.control.speed.profiles.PROFILES", "speed_profile", "profile"),
}
DEFAULT = {"speed_controller": "pid"}


def _components(raw: LocatedDict, key: str, units: dict[str, str]) -> Group:
    """One entry per component named in section ``key`` and per combination of its
    (swept) parameters; a column ``<col>.<param>`` holds a parameter of all of them."""
    import importlib

    from pathbench.core.config import describe

    path, axis, col = COMPONENTS[key]
    module, _, attr = path.rpartition(".")
    registry = getattr(importlib.import_module(module), attr)
    node = raw.get(key, DEFAULT.get(key))
    if isinstance(node, str):
        node = located(raw, {node: {}})
        node.lines = {next(iter(node)): raw.line_of(key) or 0}
    if not isinstance(node, dict) or not node:
        raise error(f"expected a mapping of {registry.kind} names to parameters", raw, key,
                    key=key)  # fmt: skip
    parts: list[Variants] = []
    owners: dict[str, dict[str, str]] = {}  # column → {component name: unit}
    for label, params in node.items():
        # an entry may be a named variant of a registered component:
        # ``mpc_dynamic: {tracker: mpc, model: dynamic}`` (the label is the axis value;
        # ``speed_controller: NAME`` in the speed_controller section)
        name = label
        if isinstance(params, dict) and axis in params:
            name = params[axis]
            params = located(params, {k: v for k, v in params.items() if k != axis})
            if label in registry and name != label:
                raise error(f"'{label}' is a registered {registry.kind}: a variant needs its "
                            "own name", node, label, key=f"{key}.{label}")  # fmt: skip
        try:
            cls = registry.get(name)
        except ConfigError as exc:
            f, ln = yamlio.where(node, label)
            if name == label and not exc.hint:
                exc = ConfigError(exc.message, hint=f"a named variant says which {registry.kind} "
                                  f"it is: {{{axis}: NAME, …}}")  # fmt: skip
            raise exc.located(file=f, line=ln, prefix=f"{key}.{label}") from None
        prefix = f"{key}.{label}"
        for pname, _, _, _ in describe(cls.Params):
            # one column may hold gains of several components (pure pursuit's k in s,
            # Stanley's k in 1/s): then its unit is given per component
            seen = owners.setdefault(f"{col}.{pname}", {})
            seen[label] = field_unit(cls.Params, pname)
            per = ", ".join(f"{u or '-'} ({n})" for n, u in seen.items())
            units[f"{col}.{pname}"] = per if len(set(seen.values())) > 1 else seen[label]
        params = located(node, {}) if params is None else params
        parts.append(Variants(_variant(axis, col, label, name, cls, params, prefix),
                              axes_of(params, prefix)))  # fmt: skip
    return Chain(parts)


def _variant(axis: str, col: str, label: str, name: str, cls: type, params: LocatedDict,
             prefix: str) -> Callable[[dict[str, Any]], Entry]:  # fmt: skip
    """How one combination of a component entry's swept parameters becomes its entry
    (the checks of :func:`~pathbench.core.config.build` run on each, when the jobs expand)."""
    keys = {f.name: sys.intern(f"{col}.{f.name}") for f in dataclasses.fields(cls.Params)}

    def make(combo: dict[str, Any]) -> Entry:
        full = dataclasses.asdict(build(cls.Params, located(params, combo), prefix=prefix))
        ax = {axis: label, **{keys[k]: v for k, v in full.items()}}
        return ax, {axis: {"name": name, "params": full}}

    return make


def contestant(job: Job) -> str:
    """The tracker a job's results are reported under: its campaign label (a named variant
    such as ``mpc_dynamic``) or, without one, its registered name."""
    return str(job.axes.get("tracker") or job.spec["tracker"]["name"])


def variant_fixed(campaign: Campaign, label: str) -> dict[str, Any]:
    """A named variant's fixed entries (``{tracker: mpc, model: dynamic}``), so that a tuned
    snippet stays a valid entry; ``{}`` for a plain registered tracker."""
    entry = (campaign.resolved.get("trackers") or {}).get(label)
    if not isinstance(entry, dict) or "tracker" not in entry:
        return {}
    return {k: v for k, v in entry.items() if not isinstance(v, list | dict)}


def _section(raw: LocatedDict, key: str) -> LocatedDict:
    node = raw.get(key) or located(raw, {})
    if not isinstance(node, dict):
        raise error("expected a mapping", raw, key, key=key)
    return node


def _settings(raw: LocatedDict, key: str, units: dict[str, str]) -> Group:
    """One entry per combination of a settings section's (swept) values (:data:`SECTIONS`)."""
    sec = SECTIONS[key]
    cls, deg = sec.cls, sec.deg_keys
    node = _section(raw, key)
    fields = [fl for fl in dataclasses.fields(cls) if fl.name not in deg.values()]
    units.update({f"{key}.{fl.name}": field_unit(cls, fl.name) for fl in fields})
    units.update({f"{key}.{d}": "deg" for d in deg})
    valid = [fl.name for fl in fields] + list(deg)
    for k in node:
        if k not in valid:
            raise error(sec.unknown, node, k, key=f"{key}.{k}", hint=suggest(str(k), valid))
    out: Group = []
    for combo in combos(axes_of(node, key)):
        try:
            vals = radians_from_degrees(combo, deg)
        except ParamError as exc:
            raise error(exc.message, node, exc.field, key=f"{key}.{exc.field}") from None
        obj = build(cls, located(node, vals), prefix=key)
        keep = sec.keep is None or getattr(obj, sec.keep)
        ax = {f"{key}.{k}": v for k, v in combo.items()}
        # a settings class may leave unused new fields out of the spec (RoadSpec.to_spec),
        # so that the ids of jobs from before they existed do not change
        fields = obj.to_spec() if hasattr(obj, "to_spec") else dataclasses.asdict(obj)
        out.append((ax, {key: fields} if keep else {}))
    return out


def _estimators(raw: LocatedDict, units: dict[str, str]) -> Group:
    """The truth, and the EKF once per combination of the (swept) sensor settings."""
    from pathbench.control.estimation import SensorSpec, estimator_rule

    names = sweep_values(raw.get("estimator", "truth"), "estimator", raw, "estimator")
    node = _section(raw, "sensors")
    for fl in dataclasses.fields(SensorSpec):
        units[f"sensors.{fl.name}"] = field_unit(SensorSpec, fl.name)
    noise = raw.get("noise")
    noisy = isinstance(noise, dict) and any(
        any(v for v in sweep_values(val, f"noise.{k}")) for k, val in noise.items()
    )
    broken = estimator_rule(list(names), bool(node), noisy)
    if broken is not None:
        key, message, hint = broken
        raise error(message, raw, key if key in raw else "estimator", key=key, hint=hint)
    out: Group = []
    for n in dict.fromkeys(names):
        if n == "truth":
            out.append(({"estimator": "truth"}, {}))
            continue
        for combo in combos(axes_of(node, "sensors")):
            spec = build(SensorSpec, located(node, combo), prefix="sensors")
            ax = {"estimator": "ekf", **{f"sensors.{k}": v for k, v in combo.items()}}
            out.append((ax, {"sensors": dataclasses.asdict(spec)}))
    return out


def _seeds(raw: LocatedDict) -> Group:
    node = raw.get("seeds", 1)
    if isinstance(node, int) and not isinstance(node, bool):
        if node < 1:
            raise error(f"a seed count must be >= 1, got {node}", raw, "seeds", key="seeds")
        vals = list(range(node))
    else:
        vals = sweep_values(node, "seeds", raw, "seeds")
        for v in vals:
            if isinstance(v, bool) or not isinstance(v, int):
                raise error(f"seeds are integers, got {v!r}", raw, "seeds", key="seeds")
    return [({"seed": int(v)}, {"seed": int(v)}) for v in vals]


# --------------------------------------------------------------------------- rules
def _check_top_speed(spec: dict[str, Any], cache: dict[int, float], raw: LocatedDict) -> None:
    """Refuse a campaign speed the simulated car cannot reach (above its top speed)."""
    from pathbench.model.vehicle.params import VehicleParams

    key = id(spec["plant"])
    if key not in cache:
        cache[key] = VehicleParams(**spec["plant"]).top_speed
    v = spec["speed_kmh"] / 3.6
    if v > cache[key]:
        why = VehicleParams(**spec["plant"]).check_speed(v)
        node = raw["speeds_kmh"]
        if isinstance(node, LocatedList) and spec["speed_kmh"] in node:
            raise error(str(why), node, node.index(spec["speed_kmh"]), key="speeds_kmh")
        raise error(str(why), raw, "speeds_kmh", key="speeds_kmh")


def _check_rates(spec: dict[str, Any], raw: LocatedDict) -> None:
    """Every sensor rate must be a whole number of simulation steps."""
    from pathbench.control.estimation import SensorSpec

    try:
        SensorSpec(**spec["sensors"]).periods(spec["sim"]["dt"])
    except ParamError as exc:
        node = raw.get("sensors")
        if isinstance(node, dict) and exc.field in node:
            raise error(exc.message, node, exc.field, key=f"sensors.{exc.field}") from None
        at = "sensors" if "sensors" in raw else "estimator"
        raise error(exc.message, raw, at, key=f"sensors.{exc.field}") from None
