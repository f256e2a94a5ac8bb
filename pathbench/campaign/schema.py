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
:class:`~pathbench.model.vehicle.params.VehicleParams`);
:data:`~pathbench.campaign.sections.SECTIONS` says which (the sections are read in
:mod:`pathbench.campaign.sections`).

Nesting order of the expansion (outermost first): course, speed, tracker,
tracker gains (in key order), speed controller, its gains, speed profile, vehicle
variants, plant variants, sim variants, noise variants, estimator and sensor
variants, road variants, seed.
"""

from __future__ import annotations

import hashlib
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path as FsPath
from typing import Any

from pathbench.campaign import trace_policy
from pathbench.campaign.files import campaign_file, load_with_includes, plain
from pathbench.campaign.job import Job
from pathbench.campaign.joblist import AxisValues, expand, job_ids
from pathbench.campaign.sections import (
    COMPONENTS,
    DEFAULT,
    _components,
    _courses,
    _estimators,
    _seeds,
    _settings,
    _speeds,
)
from pathbench.campaign.trace_policy import TracePolicy
from pathbench.campaign.vehicles import vehicle_group
from pathbench.core import yamlio
from pathbench.core.errors import ConfigError
from pathbench.core.plugins import PluginSource, load_plugin, read_plugin
from pathbench.core.registry import suggest
from pathbench.core.yamlio import LocatedDict, LocatedList, error, where
from pathbench.sim.runspec import canonical_json

TOP_KEYS = (
    "name", "description", "include", "plugins", "vehicle", "plant", "sim", "courses",
    "speeds_kmh", "trackers", "speed_controller", "speed_profile", "noise", "estimator",
    "sensors", "road", "seeds", "job_timeout_s", "claims", "traces",
)  # fmt: skip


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
    raw : LocatedDict or None
        The campaign as read, with the file and line of every key: what a campaign derived
        from this one (``pathbench tune``'s grid) is built from, so that its mistakes are
        reported at the user's lines.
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
    raw: LocatedDict | None = field(default=None, repr=False, compare=False)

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
    """Like :func:`load_campaign` from YAML text (includes resolve against the cwd).

    Parameters
    ----------
    text
        The campaign as YAML.
    file
        The name errors give for it.

    Examples
    --------
    2 courses × 2 speeds × (2 Stanley gains + pure pursuit) = 12 jobs; the 3 seeds
    collapse onto seed 0 (no job draws random numbers), 24 duplicates:

    >>> from pathbench.campaign.schema import loads_campaign
    >>> c = loads_campaign("courses: [straight, circle]\\nspeeds_kmh: [10, 20]\\n"
    ...                    "trackers: {stanley: {k: [1, 2]}, pure_pursuit: {}}\\nseeds: 3\\n")
    >>> len(c), c.duplicates
    (12, 24)
    >>> j = c.jobs[0]
    >>> j.axes["course"], j.axes["tracker.k"], j.axes["scenario"], j.job_id
    ('straight', 1.0, 'tracking', '077c8f924389')
    >>> from pathbench.core.errors import ConfigError
    >>> try:
    ...     loads_campaign("courses: [straight]\\nspeeds_kmh: [20]\\ntrackers: {stanly: {}}\\n",
    ...                    file="my.yaml")
    ... except ConfigError as exc:
    ...     print(exc.file, exc.line, exc.key, exc.hint)
    my.yaml 3 trackers.stanly did you mean 'stanley'?
    """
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
        raise error(
            "this is a study file (it has a study section): run it with `pathbench study FILE`",
            raw,
            "study",
            key="study",
        )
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
        raise error(
            f"expected a number of seconds > 0, got {timeout!r}",
            raw,
            "job_timeout_s",
            key="job_timeout_s",
        )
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
    jobs, dup, axes = expand(groups, lambda exc, fields: _locate(exc, fields, raw))
    return Campaign(
        name,
        description,
        file,
        jobs,
        axes,
        units,
        float(timeout),
        tuple(plugins),
        plain(raw),
        dup,
        traces,
        raw,
    )


def axis_values(jobs: Sequence[Job]) -> dict[str, tuple[Any, ...]]:
    """The distinct values of every axis of ``jobs``, in order of appearance."""
    values = AxisValues()
    for j in jobs:
        values.add(j.axes)
    return values.result()


def _plugins(raw: LocatedDict, src_dir: FsPath) -> list[PluginSource]:
    pl = raw.get("plugins", [])
    if not isinstance(pl, list) or not all(isinstance(p, str) for p in pl):
        raise error(
            "expected a list of plugin files or module names", raw, "plugins", key="plugins"
        )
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


# --------------------------------------------------------------------------- rules
def _locate(exc: ConfigError, fields: dict[str, Any], raw: LocatedDict) -> ConfigError:
    """A rule between a job's parts that its :class:`~pathbench.sim.runspec.RunSpec`
    refused (a speed above the car's top speed, a sensor rate that is no whole number of
    steps), placed at the campaign's line: the speed's entry, the sensor's key."""
    if exc.key == "speed_kmh":
        node = raw["speeds_kmh"]
        v = fields["speed_kmh"]
        if isinstance(node, LocatedList) and v in node:
            return error(exc.message, node, node.index(v), key="speeds_kmh")
        return error(exc.message, raw, "speeds_kmh", key="speeds_kmh")
    if exc.key and exc.key.startswith("sensors."):
        node = raw.get("sensors")
        name = exc.key.partition(".")[2]
        if isinstance(node, dict) and name in node:
            return error(exc.message, node, name, key=exc.key)
        return error(exc.message, raw, "sensors" if "sensors" in raw else "estimator", key=exc.key)
    top = (exc.key or "").split(".")[0]
    if top in raw:
        return error(exc.message, raw, top, key=exc.key, hint=exc.hint)
    return exc.located(file=raw.file)
