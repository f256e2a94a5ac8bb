"""Campaigns: YAML files that expand into jobs.

A campaign names courses × speeds × trackers (with gain sweeps) × speed
controllers × vehicle, plant, simulation and noise variants × seeds. Loading
checks every key and value and remembers its line, so every mistake is reported
as ``file:line: key.path: message (suggestion)``. Expansion is deterministic
(the nesting order below) and collapses duplicate jobs.

Schema (``pathbench validate FILE`` shows the result)::

    name: paper                     # default: the file name
    description: ...
    include: base.yaml              # shared defaults (this file wins; sim, noise,
                                    # plant and vehicle mappings merge key by key)
    plugins: [my_trackers.py]       # extra components (see pathbench.plugins)
    vehicle: e2o                    # preset or file, or a mapping:
    # vehicle: {name: e2o, mass_delta_kg: 180, mu: 0.8}   (nominal = plant)
    plant: {mass_delta_kg: [0, 180]}    # the simulated car only (controllers keep the nominal);
                                    # any vehicle field, mass_delta_kg, cornering_stiffness_scale,
                                    # iz_scale, extra_steer_delay (s, added latency)
    sim: {dt: 0.01, control_hz: 50, max_time_s: 300, divergence_cte: 5.0,
          initial_offset: 0.0, initial_heading_deg: 0.0, start: rolling, model: dynamic}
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
    sensors: {gyro_bias: 3e-4, gnss_hz: [0, 1]}   # sensor set of the EKF (pathbench.sensors)
    road: {bank_deg: 2, wind_force_n: 300, gust_std_n: 100, bump_force_std_n: 150}
    seeds: 1                        # a count (0..n-1) or a list of integers; only jobs
                                    # that draw random numbers (noise, sensors, gusts,
                                    # bumps) are multiplied, the rest collapse onto seed 0
    job_timeout_s: 120              # wall-clock limit of one job

Any scalar parameter may be swept: a list, or ``{linspace: [lo, hi, n]}``,
``{logspace: [lo, hi, n]}`` (lo and hi are the values, not exponents),
``{range: [start, stop, step]}`` (stop included if hit to 1e-9).

Nesting order of the expansion (outermost first): course, speed, tracker,
tracker gains (in key order), speed controller, its gains, speed profile, vehicle
variants, plant variants, sim variants, noise variants, estimator and sensor
variants, road variants, seed.
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import math
import typing
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path as FsPath
from typing import Any

import numpy as np

from pathbench import yamlio
from pathbench.config import build
from pathbench.errors import ConfigError
from pathbench.job import Job
from pathbench.noise import NoiseSpec
from pathbench.plugins import PluginSource, load_plugin, read_plugin
from pathbench.registry import suggest
from pathbench.runspec import canonical_json, uses_random_numbers
from pathbench.yamlio import LocatedDict, LocatedList

TOP_KEYS = (
    "name",
    "description",
    "include",
    "plugins",
    "vehicle",
    "plant",
    "sim",
    "courses",
    "speeds_kmh",
    "trackers",
    "speed_controller",
    "speed_profile",
    "noise",
    "estimator",
    "sensors",
    "road",
    "seeds",
    "job_timeout_s",
)
MERGED_KEYS = ("sim", "noise", "plant", "sensors", "road")
SWEEP_FORMS = ("linspace", "logspace", "range")
#: vehicle/plant keys that are not VehicleParams fields: name -> (unit, meaning)
VEHICLE_EXTRA = {
    "mass_delta_kg": ("kg", "added mass at the CG; yaw inertia grows in proportion"),
    "cornering_stiffness_scale": ("-", "multiplies cf and cr"),
    "iz_scale": ("-", "multiplies the yaw inertia"),
    "extra_steer_delay": ("s", "added to the steering transport delay (latency)"),
}
SIM_DEG_KEYS = {"initial_heading_deg": "initial_heading"}
ROAD_DEG_KEYS = {"bank_deg": "bank"}


# --------------------------------------------------------------------------- sweeps
def _where(node: Any, key: Any = None) -> tuple[str | None, int | None]:
    return yamlio.where(node, key)


def sweep_values(value: Any, key: str, node: Any = None, name: Any = None) -> list[Any]:
    """The values of one (possibly swept) entry.

    A scalar gives one value; a list or a ``{linspace|logspace|range: [...]}``
    mapping gives several.

    Raises
    ------
    ConfigError
        Empty sweeps, malformed sweep forms, nested lists.
    """
    file, line = _where(node, name) if node is not None else (None, None)
    if isinstance(value, list):
        if not value:
            raise ConfigError("empty sweep: give at least one value", file=file, line=line, key=key)
        for i, v in enumerate(value):
            if isinstance(v, list | dict):
                f, ln = _where(value, i)
                raise ConfigError(
                    f"a sweep holds scalars, got {v!r}",
                    file=f or file,
                    line=ln or line,
                    key=f"{key}[{i}]",
                )
        return list(value)
    if isinstance(value, dict):
        if len(value) != 1 or next(iter(value)) not in SWEEP_FORMS:
            raise ConfigError(
                f"expected a value, a list or one of {{{', '.join(SWEEP_FORMS)}: [...]}}, "
                f"got {dict(value)!r}",
                file=file,
                line=line,
                key=key,
                hint=suggest(str(next(iter(value), "")), list(SWEEP_FORMS)) if value else None,
            )
        form, args = next(iter(value.items()))
        if (
            not isinstance(args, list)
            or len(args) != 3
            or any(isinstance(a, bool) or not isinstance(a, int | float) for a in args)
        ):
            raise ConfigError(
                f"{form} takes three numbers [a, b, n], got {args!r}",
                file=file,
                line=line,
                key=f"{key}.{form}",
            )
        a, b, n = args
        if form in ("linspace", "logspace"):
            if not (float(n).is_integer() and n >= 1):
                raise ConfigError(
                    f"{form}: n must be a positive integer, got {n!r}",
                    file=file,
                    line=line,
                    key=f"{key}.{form}",
                )
            if form == "logspace":
                if not (a > 0 and b > 0):
                    raise ConfigError(
                        "logspace bounds must be > 0", file=file, line=line, key=f"{key}.{form}"
                    )
                vals = np.geomspace(a, b, int(n))
            else:
                vals = np.linspace(a, b, int(n))
            return [_tidy(float(v)) for v in vals]
        if n == 0 or (b - a) / n < 0:
            raise ConfigError(
                f"range [{a}, {b}, {n}] is empty (step 0 or pointing away)",
                file=file,
                line=line,
                key=f"{key}.range",
            )
        count = int(math.floor((b - a) / n + 1e-9)) + 1
        if count > 100_000:
            raise ConfigError(
                f"range gives {count} values", file=file, line=line, key=f"{key}.range"
            )
        ints = all(isinstance(x, int) for x in args)
        return [a + i * n if ints else _tidy(a + i * n) for i in range(count)]
    return [value]


def _tidy(v: float) -> float:
    """Round away float noise from generated sweep values (12 significant digits)."""
    return float(f"{v:.12g}")


def _axes(node: Any, prefix: str) -> list[tuple[str, list[Any]]]:
    """``[(key, values), ...]`` of a mapping whose entries may be sweeps."""
    if node is None:
        return []
    if not isinstance(node, dict):
        file, line = _where(node)
        raise ConfigError(f"expected a mapping, got {node!r}", file=file, line=line, key=prefix)
    return [(k, sweep_values(v, f"{prefix}.{k}", node, k)) for k, v in node.items()]


def _combos(axes: list[tuple[str, list[Any]]]) -> Iterable[dict[str, Any]]:
    keys = [k for k, _ in axes]
    for values in itertools.product(*[v for _, v in axes]):
        yield dict(zip(keys, values, strict=True))


def _located(src: Any, values: dict[str, Any]) -> LocatedDict:
    out = LocatedDict(values)
    out.file = getattr(src, "file", None)
    out.line = getattr(src, "line", None)
    out.lines = dict(getattr(src, "lines", {}))
    return out


def _check_keys(node: Any, valid: list[str], prefix: str, file: str, what: str) -> None:
    """Refuse keys of ``node`` not in ``valid``, with the line and a did-you-mean."""
    for k in node:
        if k not in valid:
            f, ln = _where(node, k)
            raise ConfigError(what, file=f or file, line=ln, key=f"{prefix}.{k}",
                              hint=suggest(str(k), valid))  # fmt: skip


def _unit(doc: str) -> str:
    if doc.endswith("]") and "[" in doc:
        return doc[doc.rindex("[") + 1 : -1]
    return ""


# --------------------------------------------------------------------------- campaign
@dataclass(frozen=True)
class Campaign:
    """A loaded, validated and expanded campaign.

    Attributes
    ----------
    name, description : str
    source : str | None
        The campaign file.
    jobs : tuple[Job, ...]
        Expanded jobs in deterministic order, duplicates removed.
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
    """

    name: str
    description: str
    source: str | None
    jobs: tuple[Job, ...]
    axes: dict[str, tuple[Any, ...]]
    units: dict[str, str]
    job_timeout_s: float
    plugins: tuple[PluginSource, ...]
    resolved: dict[str, Any]
    duplicates: int = 0

    def expand(self) -> list[Job]:
        """The jobs, in order."""
        return list(self.jobs)

    @property
    def campaign_hash(self) -> str:
        """Hash of the name and the ordered job ids (what the campaign *does*)."""
        ids = [j.job_id for j in self.jobs]
        return hashlib.sha256(
            canonical_json({"name": self.name, "jobs": ids}).encode()
        ).hexdigest()[:16]

    def __len__(self) -> int:
        return len(self.jobs)


def load_campaign(path: str | FsPath) -> Campaign:
    """Load, validate and expand a campaign file.

    Raises
    ------
    ConfigError
        Any mistake, with file, line and key.
    """
    raw = _load_with_includes(FsPath(path), [])
    return _build(raw, str(path))


def loads_campaign(text: str, file: str = "<string>") -> Campaign:
    """Like :func:`load_campaign` from YAML text (includes resolve against the cwd)."""
    raw = yamlio.loads(text, file=file)
    if not isinstance(raw, dict):
        raise ConfigError("a campaign must be a mapping", file=file, line=1)
    return _build(raw, file)


def _load_with_includes(path: FsPath, stack: list[FsPath]) -> LocatedDict:
    raw = yamlio.load(path)
    if not isinstance(raw, LocatedDict):
        raise ConfigError(
            "a campaign must be a mapping of keys (name, courses, …)", file=str(path), line=1
        )
    inc = raw.get("include")
    if inc is None:
        return raw
    incs = inc if isinstance(inc, list) else [inc]
    merged: LocatedDict | None = None
    for i, item in enumerate(incs):
        line = raw.line_of("include") if not isinstance(inc, list) else inc.line_of(i)
        if not isinstance(item, str):
            raise ConfigError(
                f"expected a file name, got {item!r}", file=str(path), line=line, key="include"
            )
        target = (path.parent / item).resolve()
        if target in stack or target == path.resolve():
            raise ConfigError(
                f"include cycle through {item}", file=str(path), line=line, key="include"
            )
        if not target.is_file():
            raise ConfigError(
                f"included file not found: {item}", file=str(path), line=line, key="include"
            )
        base = _load_with_includes(target, [*stack, path.resolve()])
        merged = base if merged is None else _merge(merged, base)
    assert merged is not None
    own = _located(raw, {k: v for k, v in raw.items() if k != "include"})
    return _merge(merged, own)


def _merge(base: LocatedDict, over: LocatedDict) -> LocatedDict:
    out = _located(base, dict(base))
    for k, v in over.items():
        mergeable = k in MERGED_KEYS or (k == "vehicle" and isinstance(v, dict))
        if mergeable and isinstance(v, dict) and isinstance(base.get(k), dict):
            m = _located(base[k], dict(base[k]))
            for kk, vv in v.items():
                m[kk] = vv
                m.lines[kk] = v.line_of(kk) or 0
            m.file = getattr(v, "file", m.file)
            out[k] = m
        else:
            out[k] = v
        out.lines[k] = over.line_of(k) or 0
    out.file = over.file
    return out


def _plain(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {str(k): _plain(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_plain(v) for v in obj]
    return obj


def _build(raw: LocatedDict, file: str) -> Campaign:
    for key in raw:
        if key not in TOP_KEYS:
            raise ConfigError(
                "unknown key",
                file=raw.file or file,
                line=raw.line_of(key),
                key=str(key),
                hint=suggest(str(key), list(TOP_KEYS)),
            )
    for need in ("courses", "speeds_kmh", "trackers"):
        if need not in raw:
            raise ConfigError(f"missing required key '{need}'", file=raw.file or file, line=1)
    src_dir = FsPath(file).parent if file and not file.startswith("<") else FsPath.cwd()

    def err(msg: str, key: str, node: Any = raw, name: Any = None, hint: str | None = None):
        f, ln = _where(node, name if name is not None else key)
        return ConfigError(msg, file=f or file, line=ln, key=key, hint=hint)

    name = raw.get("name", FsPath(file).stem if file else "campaign")
    if not isinstance(name, str) or not name.strip() or "/" in name:
        raise err("expected a plain name (no '/')", "name")
    description = raw.get("description", "")
    if not isinstance(description, str):
        raise err("expected a string", "description")

    # plugins first: they may register trackers and courses used below
    plugins: list[PluginSource] = []
    pl = raw.get("plugins", [])
    if not isinstance(pl, list) or not all(isinstance(p, str) for p in pl):
        raise err("expected a list of plugin files or module names", "plugins")
    for i, p in enumerate(pl):
        try:
            plug = read_plugin(p, src_dir)
            load_plugin(plug)
        except ConfigError as exc:
            f, ln = _where(pl, i)
            raise exc.located(file=f, line=ln, prefix=f"plugins[{i}]") from None
        plugins.append(plug)

    timeout = raw.get("job_timeout_s", 120.0)
    if isinstance(timeout, bool) or not isinstance(timeout, int | float) or not timeout > 0:
        raise err(f"expected a number of seconds > 0, got {timeout!r}", "job_timeout_s")

    units: dict[str, str] = {"speed_kmh": "km/h"}
    groups: list[list[tuple[dict[str, Any], dict[str, Any]]]] = [
        _courses(raw, file, src_dir),
        _speeds(raw, file),
        _trackers(raw, file, units),
    ]
    groups.append(_speed_controllers(raw, file, units))
    if "speed_profile" in raw:
        groups.append(_profiles(raw, file, units))
    vehicles = _vehicles(raw, file, src_dir, units)
    groups.append(vehicles)
    groups.append(_sims(raw, file, units))
    groups.append(_noise(raw, file, units))
    groups.append(_estimators(raw, file, units))
    groups.append(_roads(raw, file, units))
    groups.append(_seeds(raw, file))

    jobs: list[Job] = []
    seen: set[str] = set()
    dup = 0
    top_speeds: dict[int, float] = {}  # id of a plant dict (shared by its jobs) → top speed
    for parts in itertools.product(*groups):
        spec: dict[str, Any] = {}
        axes: dict[str, Any] = {}
        for ax, sp in parts:
            axes.update(ax)
            spec.update(sp)
        _check_top_speed(spec, top_speeds, raw, file)
        if "sensors" in spec:
            _check_rates(spec, raw, file)
        if not uses_random_numbers(spec):
            # the seed cannot change this job: seed sweeps collapse onto seed 0
            spec["seed"] = 0
            axes["seed"] = 0
        job = Job(spec=spec, axes=axes)
        jid = job.job_id
        if jid in seen:
            dup += 1
            continue
        seen.add(jid)
        jobs.append(job)
    axis_values: dict[str, tuple[Any, ...]] = {}
    for j in jobs:
        for k, v in j.axes.items():
            vals = axis_values.setdefault(k, ())
            if v not in vals:
                axis_values[k] = (*vals, v)
    return Campaign(
        name=name,
        description=description,
        source=file,
        jobs=tuple(jobs),
        axes=axis_values,
        units=units,
        job_timeout_s=float(timeout),
        plugins=tuple(plugins),
        resolved=_plain(raw),
        duplicates=dup,
    )


Group = list[tuple[dict[str, Any], dict[str, Any]]]


def _courses(raw: LocatedDict, file: str, src_dir: FsPath) -> Group:
    from pathbench.courses import COURSES, build_course, course_spec, load_course

    node = raw["courses"]
    items = node if isinstance(node, list) else [node]
    if not items:
        f, ln = _where(raw, "courses")
        raise ConfigError(
            "empty list: give at least one course", file=f or file, line=ln, key="courses"
        )
    out: Group = []
    for i, item in enumerate(items):
        key = f"courses[{i}]" if isinstance(node, list) else "courses"
        f, ln = _where(node, i) if isinstance(node, LocatedList) else _where(raw, "courses")
        f = f or file
        if isinstance(item, str):
            spec = item
            cand = src_dir / item
            if (item.endswith((".yaml", ".yml", ".csv")) or "/" in item) and cand.is_file():
                spec = str(cand)
            try:
                courses = [load_course(spec)]
            except ConfigError as exc:
                raise _referenced(exc, f, ln, key, None if exc.file else key) from None
        elif isinstance(item, dict):
            kind = item.get("kind")
            if kind is None:
                raise ConfigError("a course mapping needs 'kind'", file=f, line=ln, key=key)
            if kind not in COURSES:
                kf, kl = _where(item, "kind")
                raise ConfigError(
                    f"unknown course kind '{kind}'",
                    file=kf or f,
                    line=kl,
                    key=f"{key}.kind",
                    hint=suggest(str(kind), COURSES.names()),
                )
            cname = item.get("name")
            params_axes = _axes(
                _located(item, {k: v for k, v in item.items() if k not in ("kind", "name")}), key
            )
            courses = []
            for combo in _combos(params_axes):
                label = cname or kind
                if not cname and combo:
                    label = f"{kind}(" + ",".join(f"{k}={v}" for k, v in combo.items()) + ")"
                try:
                    courses.append(
                        build_course(str(kind), _located(item, combo), name=label, prefix=key)
                    )
                except ConfigError as exc:
                    prefix = None if exc.key else f"{key}.kind"
                    raise _referenced(exc, f, ln, key, prefix) from None
        else:
            raise ConfigError(
                f"expected a course name, file or mapping, got {item!r}", file=f, line=ln, key=key
            )
        for c in courses:
            out.append(({"course": c.name}, {"course": course_spec(c)}))
    return out


def _referenced(
    exc: ConfigError, file: str, line: int | None, key: str, prefix: str | None
) -> ConfigError:
    """Locate an error met while reading a file the campaign names.

    An error about the referenced file as a whole (not found, unreadable: it has a file
    but no line) is reported at the campaign's line, naming that file:
    ``x.yaml:4: courses[2]: courses/gone.yaml: file not found``. An error at a line of
    the referenced file stays there, where the fix is; other errors get ``prefix``.
    """
    if exc.file and exc.file != file and exc.line is None:
        return ConfigError(
            f"{exc.file}: {exc.message}", file=file, line=line, key=exc.key or key, hint=exc.hint
        )
    return exc.located(file=file, line=line, prefix=prefix)


def _check_top_speed(
    spec: dict[str, Any], cache: dict[int, float], raw: LocatedDict, file: str
) -> None:
    """Refuse a campaign speed the simulated car cannot reach (above its top speed)."""
    from pathbench.vehicle.params import VehicleParams

    key = id(spec["plant"])
    if key not in cache:
        cache[key] = VehicleParams(**spec["plant"]).top_speed
    v = spec["speed_kmh"] / 3.6
    if v > cache[key]:
        why = VehicleParams(**spec["plant"]).check_speed(v)
        node = raw["speeds_kmh"]
        if isinstance(node, LocatedList) and spec["speed_kmh"] in node:
            f, ln = _where(node, node.index(spec["speed_kmh"]))
        else:
            f, ln = _where(raw, "speeds_kmh")
        raise ConfigError(str(why), file=f or file, line=ln, key="speeds_kmh")


def _speeds(raw: LocatedDict, file: str) -> Group:
    vals = sweep_values(raw["speeds_kmh"], "speeds_kmh", raw, "speeds_kmh")
    out: Group = []
    for i, v in enumerate(vals):
        f, ln = (
            _where(raw["speeds_kmh"], i)
            if isinstance(raw["speeds_kmh"], LocatedList)
            else _where(raw, "speeds_kmh")
        )
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            raise ConfigError(
                f"expected a speed in km/h, got {v!r}", file=f or file, line=ln, key="speeds_kmh"
            )
        if not v > 0:
            raise ConfigError(
                f"speeds must be > 0 km/h, got {v:g}", file=f or file, line=ln, key="speeds_kmh"
            )
        out.append(({"speed_kmh": float(v)}, {"speed_kmh": float(v)}))
    return out


def _component_group(
    node: Any,
    raw: LocatedDict,
    key: str,
    registry: Any,
    file: str,
    axis: str,
    col: str,
    units: dict[str, str],
) -> Group:
    from pathbench.config import describe

    f, ln = _where(raw, key)
    if isinstance(node, str):
        node = _located(raw, {node: {}})
        node.lines = {next(iter(node)): ln or 0}
    if not isinstance(node, dict) or not node:
        raise ConfigError(
            f"expected a mapping of {registry.kind} names to parameters",
            file=f or file,
            line=ln,
            key=key,
        )
    out: Group = []
    owners: dict[str, dict[str, str]] = {}  # column → {component name: unit}
    for name, params in node.items():
        nf, nl = _where(node, name)
        try:
            cls = registry.get(name)
        except ConfigError as exc:
            raise exc.located(file=nf or file, line=nl, prefix=f"{key}.{name}") from None
        if params is None:
            params = _located(node, {})
        prefix = f"{key}.{name}"
        for pname, _, _, doc in describe(cls.Params):
            # one column may hold gains of several components (pure pursuit's k [s],
            # Stanley's k [1/s]): then its unit is given per component
            seen = owners.setdefault(f"{col}.{pname}", {})
            seen[name] = _unit(doc)
            units[f"{col}.{pname}"] = (
                next(iter(seen.values()))
                if len(set(seen.values())) == 1
                else ", ".join(f"{u or '-'} ({n})" for n, u in seen.items())
            )
        for combo in _combos(_axes(params, prefix)):
            p = build(cls.Params, _located(params, combo), prefix=prefix)
            full = dataclasses.asdict(p)
            ax = {axis: name, **{f"{col}.{k}": v for k, v in full.items()}}
            out.append((ax, {axis: {"name": name, "params": full}}))
    return out


def _trackers(raw: LocatedDict, file: str, units: dict[str, str]) -> Group:
    from pathbench.trackers import TRACKERS

    return _component_group(
        raw["trackers"], raw, "trackers", TRACKERS, file, "tracker", "tracker", units
    )


def _speed_controllers(raw: LocatedDict, file: str, units: dict[str, str]) -> Group:
    from pathbench.speed import SPEED_CONTROLLERS

    node = raw.get("speed_controller", "pid")
    return _component_group(
        node, raw, "speed_controller", SPEED_CONTROLLERS, file, "speed_controller", "speed", units
    )


def _profiles(raw: LocatedDict, file: str, units: dict[str, str]) -> Group:
    from pathbench.speed.profiles import PROFILES

    return _component_group(raw["speed_profile"], raw, "speed_profile", PROFILES, file,
                            "speed_profile", "profile", units)  # fmt: skip


def apply_overrides(base: Any, overrides: dict[str, Any], node: Any, prefix: str) -> Any:
    """Vehicle overrides: field values, then ``mass_delta_kg`` (adds mass; Iz scales with
    it), then ``cornering_stiffness_scale`` (cf and cr), ``iz_scale`` and ``extra_steer_delay``."""
    from pathbench.vehicle.params import VehicleParams

    fields = {k: v for k, v in overrides.items() if k not in VEHICLE_EXTRA}
    veh = build(VehicleParams, _located(node, fields), prefix=prefix, base=base)
    dm = overrides.get("mass_delta_kg", 0.0)
    if isinstance(dm, bool) or not isinstance(dm, int | float):
        f, ln = _where(node, "mass_delta_kg")
        raise ConfigError(
            f"expected a number, got {dm!r}", file=f, line=ln, key=f"{prefix}.mass_delta_kg"
        )
    if dm:
        if veh.mass + dm <= 0:
            f, ln = _where(node, "mass_delta_kg")
            raise ConfigError(
                f"the mass would be {veh.mass + dm:g} kg",
                file=f,
                line=ln,
                key=f"{prefix}.mass_delta_kg",
            )
        # added load at the CG: mass grows, yaw inertia in proportion (same radius of gyration)
        veh = veh.replace(mass=veh.mass + dm, iz=veh.iz * (veh.mass + dm) / veh.mass)
    for key in ("cornering_stiffness_scale", "iz_scale"):
        if key not in overrides:
            continue
        k = overrides[key]
        number = isinstance(k, int | float) and not isinstance(k, bool)
        if not (number and math.isfinite(k) and k > 0):
            f, ln = _where(node, key)
            raise ConfigError(
                f"expected a factor > 0, got {k!r}", file=f, line=ln, key=f"{prefix}.{key}"
            )
        if k != 1:
            if key == "iz_scale":
                veh = veh.replace(iz=veh.iz * k)
            else:
                veh = veh.replace(cf=veh.cf * k, cr=veh.cr * k)
    if "extra_steer_delay" in overrides:
        d = overrides["extra_steer_delay"]
        number = isinstance(d, int | float) and not isinstance(d, bool)
        if not (number and math.isfinite(d) and veh.steer_delay + d >= 0):
            f, ln = _where(node, "extra_steer_delay")
            raise ConfigError(f"expected a delay in s (total >= 0), got {d!r}", file=f, line=ln,
                              key=f"{prefix}.extra_steer_delay")  # fmt: skip
        if d:
            veh = veh.replace(steer_delay=veh.steer_delay + d)
    return veh


def _vehicles(raw: LocatedDict, file: str, src_dir: FsPath, units: dict[str, str]) -> Group:
    from pathbench.vehicle.params import VehicleParams, field_units
    from pathbench.vehicle_files import load_vehicle

    node = raw.get("vehicle", "e2o")
    f, ln = _where(raw, "vehicle")
    if isinstance(node, str):
        node = _located(raw, {"name": node})
        node.lines = {"name": ln or 0}
    if not isinstance(node, dict):
        raise ConfigError(
            "expected a preset name, a file or a mapping with 'name'",
            file=f or file,
            line=ln,
            key="vehicle",
        )
    vname = node.get("name", "e2o")
    nf, nl = _where(node, "name")
    if not isinstance(vname, str):
        raise ConfigError(
            f"expected a preset name or file, got {vname!r}",
            file=nf or file,
            line=nl,
            key="vehicle.name",
        )
    spec = vname
    if (vname.endswith((".yaml", ".yml")) or "/" in vname) and (src_dir / vname).is_file():
        spec = str(src_dir / vname)
    try:
        base = load_vehicle(spec)
    except ConfigError as exc:
        pre = None if exc.file else "vehicle.name"
        raise _referenced(exc, nf or file, nl, "vehicle", pre) from None
    fu = field_units()
    valid = [fl.name for fl in dataclasses.fields(VehicleParams)] + list(VEHICLE_EXTRA)
    v_over = _located(node, {k: v for k, v in node.items() if k != "name"})
    plant = raw.get("plant") or _located(raw, {})
    for sect, mapping in (("vehicle", v_over), ("plant", plant)):
        if not isinstance(mapping, dict):
            pf, pl = _where(raw, sect)
            raise ConfigError("expected a mapping", file=pf or file, line=pl, key=sect)
        _check_keys(mapping, valid, sect, file, "unknown parameter")
        for k in mapping:
            units[f"{sect}.{k}"] = VEHICLE_EXTRA[k][0] if k in VEHICLE_EXTRA else fu.get(k, "")
    out: Group = []
    plant_combos = list(_combos(_axes(plant, "plant")))
    for vc in _combos(_axes(v_over, "vehicle")):
        nominal = apply_overrides(base, vc, v_over, "vehicle")
        for pc in plant_combos:
            real = apply_overrides(nominal, pc, plant, "plant")
            ax = {
                "vehicle": base.name,
                **{f"vehicle.{k}": v for k, v in vc.items()},
                **{f"plant.{k}": v for k, v in pc.items()},
            }
            out.append((ax, {"vehicle": nominal.to_dict(), "plant": real.to_dict()}))
    return out


def _to_radians(
    combo: dict[str, Any], deg_keys: dict[str, str], node: Any, file: str, prefix: str
) -> dict[str, Any]:
    """``combo`` with each ``*_deg`` key replaced by its radian field."""
    vals = dict(combo)
    for deg_key, rad_key in deg_keys.items():
        if deg_key in vals:
            v = vals.pop(deg_key)
            if isinstance(v, bool) or not isinstance(v, int | float):
                f, ln = _where(node, deg_key)
                raise ConfigError(f"expected a number, got {v!r}", file=f or file, line=ln,
                                  key=f"{prefix}.{deg_key}")  # fmt: skip
            vals[rad_key] = math.radians(v)
    return vals


def _sims(raw: LocatedDict, file: str, units: dict[str, str]) -> Group:
    from pathbench.sim import SimSettings

    node = raw.get("sim") or _located(raw, {})
    if not isinstance(node, dict):
        f, ln = _where(raw, "sim")
        raise ConfigError("expected a mapping", file=f or file, line=ln, key="sim")
    hints = typing.get_type_hints(SimSettings)
    for fl in dataclasses.fields(SimSettings):
        if fl.name in SIM_DEG_KEYS.values():
            continue
        units[f"sim.{fl.name}"] = _unit(fl.metadata.get("doc", ""))
    units["sim.initial_heading_deg"] = "deg"
    valid = [k for k in hints if k not in SIM_DEG_KEYS.values()] + list(SIM_DEG_KEYS)
    _check_keys(node, valid, "sim", file, "unknown setting")
    out: Group = []
    for combo in _combos(_axes(node, "sim")):
        vals = _to_radians(combo, SIM_DEG_KEYS, node, file, "sim")
        s = build(SimSettings, _located(node, vals), prefix="sim")
        out.append(({f"sim.{k}": v for k, v in combo.items()}, {"sim": dataclasses.asdict(s)}))
    return out


def _noise(raw: LocatedDict, file: str, units: dict[str, str]) -> Group:
    node = raw.get("noise") or _located(raw, {})
    for fl in dataclasses.fields(NoiseSpec):
        units[f"noise.{fl.name}"] = _unit(fl.metadata.get("doc", ""))
    out: Group = []
    for combo in _combos(_axes(node, "noise")):
        n = build(NoiseSpec, _located(node, combo), prefix="noise")
        out.append(({f"noise.{k}": v for k, v in combo.items()}, {"noise": dataclasses.asdict(n)}))
    return out


def _seeds(raw: LocatedDict, file: str) -> Group:
    node = raw.get("seeds", 1)
    f, ln = _where(raw, "seeds")
    if isinstance(node, int) and not isinstance(node, bool):
        if node < 1:
            raise ConfigError(
                f"a seed count must be >= 1, got {node}", file=f or file, line=ln, key="seeds"
            )
        vals = list(range(node))
    else:
        vals = sweep_values(node, "seeds", raw, "seeds")
        for v in vals:
            if isinstance(v, bool) or not isinstance(v, int):
                raise ConfigError(
                    f"seeds are integers, got {v!r}", file=f or file, line=ln, key="seeds"
                )
    return [({"seed": int(v)}, {"seed": int(v)}) for v in vals]


def _check_rates(spec: dict[str, Any], raw: LocatedDict, file: str) -> None:
    """Every sensor rate must be a whole number of simulation steps."""
    from pathbench.config import ParamError
    from pathbench.sensors import SensorSpec

    try:
        SensorSpec(**spec["sensors"]).periods(spec["sim"]["dt"])
    except ParamError as exc:
        node = raw.get("sensors")
        f, ln = None, None
        if isinstance(node, dict) and exc.field in node:
            f, ln = _where(node, exc.field)
        if ln is None:
            f, ln = _where(raw, "sensors" if "sensors" in raw else "estimator")
        raise ConfigError(str(exc.message), file=f or file, line=ln,
                          key=f"sensors.{exc.field}") from None  # fmt: skip


def _section(raw: LocatedDict, key: str, file: str) -> LocatedDict:
    node = raw.get(key) or _located(raw, {})
    if not isinstance(node, dict):
        f, ln = _where(raw, key)
        raise ConfigError("expected a mapping", file=f or file, line=ln, key=key)
    return node


def _estimators(raw: LocatedDict, file: str, units: dict[str, str]) -> Group:
    from pathbench.sensors import SensorSpec, estimator_rule

    names = sweep_values(raw.get("estimator", "truth"), "estimator", raw, "estimator")
    node = _section(raw, "sensors", file)
    for fl in dataclasses.fields(SensorSpec):
        units[f"sensors.{fl.name}"] = _unit(fl.metadata.get("doc", ""))
    noise = raw.get("noise")
    noisy = isinstance(noise, dict) and any(
        any(v for v in sweep_values(val, f"noise.{k}")) for k, val in noise.items()
    )
    broken = estimator_rule(list(names), bool(node), noisy)
    if broken is not None:
        key, message, hint = broken
        f, ln = _where(raw, key if key in raw else "estimator")
        raise ConfigError(message, file=f or file, line=ln, key=key, hint=hint)
    out: Group = []
    for n in dict.fromkeys(names):
        if n == "truth":
            out.append(({"estimator": "truth"}, {}))
            continue
        for combo in _combos(_axes(node, "sensors")):
            spec = build(SensorSpec, _located(node, combo), prefix="sensors")
            ax = {"estimator": "ekf", **{f"sensors.{k}": v for k, v in combo.items()}}
            out.append((ax, {"sensors": dataclasses.asdict(spec)}))
    return out


def _roads(raw: LocatedDict, file: str, units: dict[str, str]) -> Group:
    from pathbench.road import RoadSpec

    node = _section(raw, "road", file)
    for fl in dataclasses.fields(RoadSpec):
        if fl.name not in ROAD_DEG_KEYS.values():
            units[f"road.{fl.name}"] = _unit(fl.metadata.get("doc", ""))
    units["road.bank_deg"] = "deg"
    deg = ROAD_DEG_KEYS.values()
    valid = [fl.name for fl in dataclasses.fields(RoadSpec) if fl.name not in deg]
    _check_keys(node, [*valid, *ROAD_DEG_KEYS], "road", file, "unknown disturbance")
    out: Group = []
    for combo in _combos(_axes(node, "road")):
        vals = _to_radians(combo, ROAD_DEG_KEYS, node, file, "road")
        road = build(RoadSpec, _located(node, vals), prefix="road")
        ax = {f"road.{k}": v for k, v in combo.items()}
        out.append((ax, {"road": dataclasses.asdict(road)} if road.active else {}))
    return out
