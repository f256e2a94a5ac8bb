"""The sections of a campaign file, each read into its group of entries (the axes a job
gets from it, and its part of the job spec): courses, speeds, the components (trackers and
speed controllers, with their gain sweeps and named variants), the settings sections (sim,
noise, road), the estimator and its sensors, the seeds. :mod:`pathbench.campaign.schema`
checks the file as a whole and expands the groups into jobs.
"""

from __future__ import annotations

import dataclasses
import math
import sys
from collections.abc import Callable, Sequence
from pathlib import Path as FsPath
from typing import Any, NamedTuple

from pathbench.campaign.files import located
from pathbench.campaign.joblist import Chain, Entry, Variants
from pathbench.core import yamlio
from pathbench.core.config import ParamError, build, field_unit, radians_from_degrees
from pathbench.core.errors import ConfigError
from pathbench.core.registry import suggest
from pathbench.core.sweeps import axes_of, combos, sweep_values
from pathbench.core.yamlio import LocatedDict, LocatedList, error
from pathbench.model.disturbances import RoadSpec
from pathbench.model.noise import NoiseSpec
from pathbench.sim.settings import SimSettings

SIM_DEG_KEYS = {"initial_heading_deg": "initial_heading"}
ROAD_DEG_KEYS = {"bank_deg": "bank"}

Group = Sequence[Entry]  # a section's entries (axes, spec part): a list, or built on demand


class SettingsSection(NamedTuple):
    """A section that is one settings dataclass, every field sweepable: ``deg_keys`` are
    the degree-valued names the campaign uses for radian fields, ``unknown`` names an
    unknown key. The section's name is the :class:`~pathbench.sim.runspec.RunSpec` field
    the settings go to."""

    cls: type
    deg_keys: dict[str, str] = {}
    unknown: str = "unknown parameter"


#: the sections that are one settings dataclass each
SECTIONS = {
    "sim": SettingsSection(SimSettings, SIM_DEG_KEYS, "unknown setting"),
    "noise": SettingsSection(NoiseSpec),
    "road": SettingsSection(RoadSpec, ROAD_DEG_KEYS, "unknown disturbance"),
}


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


def _courses(raw: LocatedDict, src_dir: FsPath) -> Group:
    from pathbench.model.courses import COURSES, build_course, load_course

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
                raise error(
                    f"unknown course kind '{kind}'",
                    item,
                    "kind",
                    key=f"{key}.kind",
                    hint=suggest(str(kind), COURSES.names()),
                )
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
            raise error(
                f"expected a course name, file or mapping, got {item!r}", at, at_name, key=key
            )
        out += [({"course": c.name}, {"course": c}) for c in courses]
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


def _tracker(name: str, params: Any) -> dict[str, Any]:
    return {"tracker": name, "tracker_params": params}


def _speed_controller(name: str, params: Any) -> dict[str, Any]:
    return {"speed_controller": name, "speed_params": params}


def _profile(name: str, params: Any) -> dict[str, Any]:
    return {"profile": {"name": name, "params": dataclasses.asdict(params)}}


#: a component entry's part of a run: axis → its :class:`~pathbench.sim.runspec.RunSpec` fields
FRAGMENT: dict[str, Callable[[str, Any], dict[str, Any]]] = {
    "tracker": _tracker,
    "speed_controller": _speed_controller,
    "speed_profile": _profile,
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
        raise error(f"expected a mapping of {registry.kind} names to parameters", raw, key, key=key)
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
                raise error(
                    f"'{label}' is a registered {registry.kind}: a variant needs its own name",
                    node,
                    label,
                    key=f"{key}.{label}",
                )
        try:
            cls = registry.get(name)
        except ConfigError as exc:
            f, ln = yamlio.where(node, label)
            if name == label and not exc.hint:
                exc = ConfigError(
                    exc.message,
                    hint=f"a named variant says which {registry.kind} it is: {{{axis}: NAME, …}}",
                )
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
        axes = axes_of(params, prefix, node, label)  # first: params may be no mapping
        parts.append(Variants(_variant(axis, col, label, name, cls, params, prefix), axes))
    return Chain(parts)


def _variant(
    axis: str, col: str, label: str, name: str, cls: type, params: LocatedDict, prefix: str
) -> Callable[[dict[str, Any]], Entry]:
    """How one combination of a component entry's swept parameters becomes its entry
    (the checks of :func:`~pathbench.core.config.build` run on each, when the jobs expand)."""
    keys = {f.name: sys.intern(f"{col}.{f.name}") for f in dataclasses.fields(cls.Params)}

    part = FRAGMENT[axis]

    def make(combo: dict[str, Any]) -> Entry:
        obj = build(cls.Params, located(params, combo), prefix=prefix)
        ax = {axis: label, **{keys[f]: getattr(obj, f) for f in keys}}
        return ax, part(name, obj)

    return make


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
        out.append(({f"{key}.{k}": v for k, v in combo.items()}, {key: obj}))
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
            out.append((ax, {"sensors": spec}))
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
