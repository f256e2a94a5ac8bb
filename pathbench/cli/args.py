"""Reading the command line's values: ``KEY=VALUE`` assignments (numbers as in a
campaign), angles in degrees, and ``simulate``'s options as a run spec."""

from __future__ import annotations

from typing import Any

from pathbench.core.errors import ConfigError


def parse_assignments(items: list[str] | None, option: str) -> dict[str, Any]:
    """``["k=3", "d=2.0"]`` → ``{"k": 3, "d": 2.0}`` (values parsed as in a campaign file,
    so ``1e-3`` is a number)."""
    from pathbench.core.yamlio import scalar

    out: dict[str, Any] = {}
    for item in items or []:
        if "=" not in item:
            raise ConfigError(f"expected KEY=VALUE, got {item!r}", key=option)
        key, _, raw = item.partition("=")
        key = key.strip()
        if not key:
            raise ConfigError(f"missing key in {item!r}", key=option)
        out[key] = scalar(raw)
    return out


def degrees_in(values: dict[str, Any], deg_keys: dict[str, str], option: str) -> dict[str, Any]:
    """Angles on the command line have the campaign's names and unit: ``bank_deg=2``
    [deg] becomes the radian field ``bank``; the radian name itself is refused."""
    from pathbench.core.config import ParamError, radians_from_degrees

    for deg_key, rad_key in deg_keys.items():
        if rad_key in values:
            raise ConfigError(
                f"unknown key '{rad_key}'",
                key=option,
                hint=f"give {deg_key}=… in degrees, as in a campaign",
            )
    try:
        return radians_from_degrees(values, deg_keys)
    except ParamError as exc:
        raise ConfigError(exc.message, key=f"{option}.{exc.field}") from None


#: the rule keys of a run spec, as the options of ``simulate`` that set them
_OPTION_OF = {
    "speed_kmh": "--speed-kmh",
    "sensors": "--sensor",
    "estimator": "--estimator",
}


def _as_option(exc: ConfigError) -> ConfigError:
    """A run-spec error with its key named as the command-line option that set it."""
    key = exc.key or ""
    head, dot, rest = key.partition(".")
    if head == "speed_profile" and rest:  # speed_profile.curvature.a_lat_max
        key = f"--profile-set {rest.partition('.')[2] or rest}"
    elif head in _OPTION_OF:
        key = _OPTION_OF[head] + (dot + rest if rest else "")
    return ConfigError(exc.message, file=exc.file, line=exc.line, key=key or None, hint=exc.hint)


def simulate_spec(
    *,
    course: str,
    speed_kmh: float,
    tracker: str,
    set_: list[str] | None,
    vehicle: str,
    vset: list[str] | None,
    speed_controller: str,
    speed_set: list[str] | None,
    sim_set: list[str] | None,
    estimator: str,
    sensor_set: list[str] | None,
    road_set: list[str] | None,
    seed: int,
    profile: str | None = None,
    profile_set: list[str] | None = None,
) -> Any:
    """The run spec of ``simulate``'s options (errors named by the option that set them)."""
    from pathbench.campaign.sections import ROAD_DEG_KEYS, SIM_DEG_KEYS
    from pathbench.control.estimation import SensorSpec
    from pathbench.core.config import build
    from pathbench.model.disturbances import RoadSpec
    from pathbench.model.vehicle.params import VehicleParams
    from pathbench.model.vehicle_files import load_vehicle
    from pathbench.sim.runspec import RunSpec
    from pathbench.sim.settings import SimSettings

    if not speed_kmh > 0:
        raise ConfigError(f"must be > 0, got {speed_kmh:g}", key="--speed-kmh")
    veh = load_vehicle(vehicle)
    if vset:
        veh = build(VehicleParams, parse_assignments(vset, "--vset"), prefix="--vset", base=veh)
    sim_vals = degrees_in(parse_assignments(sim_set, "--sim"), SIM_DEG_KEYS, "--sim")
    road_vals = degrees_in(parse_assignments(road_set, "--road"), ROAD_DEG_KEYS, "--road")
    sensors: Any = parse_assignments(sensor_set, "--sensor")
    if estimator == "ekf":
        sensors = build(SensorSpec, sensors, prefix="--sensor")
    try:
        spec = RunSpec.create(
            course=course,
            speed_kmh=speed_kmh,
            tracker=tracker,
            tracker_params=parse_assignments(set_, "--set"),
            vehicle=veh,
            speed_controller=speed_controller,
            speed_params=parse_assignments(speed_set, "--speed-set"),
            sim=build(SimSettings, sim_vals, prefix="--sim"),
            estimator=estimator,
            sensors=sensors,
            road=build(RoadSpec, road_vals, prefix="--road"),
            profile=None
            if profile is None
            else (profile, parse_assignments(profile_set, "--profile-set")),
            seed=seed,
        )
    except ConfigError as exc:
        raise _as_option(exc) from None
    return spec
