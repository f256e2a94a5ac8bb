"""The vehicle and plant sections of a campaign: the nominal vehicle the controllers are
designed on, and the perturbed car that is simulated (model mismatch)."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path as FsPath
from typing import Any

from pathbench.campaign.files import located
from pathbench.core.config import build
from pathbench.core.errors import ConfigError
from pathbench.core.registry import suggest
from pathbench.core.sweeps import axes_of, combos
from pathbench.core.yamlio import LocatedDict, error

#: vehicle/plant keys that are not VehicleParams fields: name -> (unit, meaning)
VEHICLE_EXTRA = {
    "mass_delta_kg": ("kg", "added mass at the CG; yaw inertia grows in proportion"),
    "cornering_stiffness_scale": ("-", "multiplies cf and cr"),
    "drive_force_scale": ("-", "multiplies max_drive_force and max_drive_power (a weaker motor)"),
    "rolling_resistance_scale": ("-", "multiplies c_rr"),
    "iz_scale": ("-", "multiplies the yaw inertia"),
    "extra_steer_delay": ("s", "added to the steering transport delay (latency)"),
}

Group = list[tuple[dict[str, Any], dict[str, Any]]]


def _number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)


def apply_overrides(base: Any, overrides: dict[str, Any], node: Any, prefix: str) -> Any:
    """Vehicle overrides: field values, then ``mass_delta_kg`` (adds mass; Iz scales with
    it), then ``cornering_stiffness_scale`` (cf and cr), ``iz_scale``, ``drive_force_scale``
    (max drive force and power), ``rolling_resistance_scale`` (c_rr) and
    ``extra_steer_delay``."""
    from pathbench.model.vehicle.params import VehicleParams

    fields = {k: v for k, v in overrides.items() if k not in VEHICLE_EXTRA}
    veh = build(VehicleParams, located(node, fields), prefix=prefix, base=base)

    def bad(key: str, message: str) -> ConfigError:
        return error(message, node, key, key=f"{prefix}.{key}")

    dm = overrides.get("mass_delta_kg", 0.0)
    if isinstance(dm, bool) or not isinstance(dm, int | float):
        raise bad("mass_delta_kg", f"expected a number, got {dm!r}")
    if dm:
        if veh.mass + dm <= 0:
            raise bad("mass_delta_kg", f"the mass would be {veh.mass + dm:g} kg")
        # added load at the CG: mass grows, yaw inertia in proportion (same radius of gyration)
        veh = veh.replace(mass=veh.mass + dm, iz=veh.iz * (veh.mass + dm) / veh.mass)
    for key in (
        "cornering_stiffness_scale",
        "iz_scale",
        "drive_force_scale",
        "rolling_resistance_scale",
    ):
        k = overrides.get(key, 1.0)
        if not (_number(k) and k > 0):
            raise bad(key, f"expected a factor > 0, got {k!r}")
        if k == 1:
            continue
        if key == "iz_scale":
            veh = veh.replace(iz=veh.iz * k)
        elif key == "cornering_stiffness_scale":
            veh = veh.replace(cf=veh.cf * k, cr=veh.cr * k)
        elif key == "drive_force_scale":
            veh = veh.replace(
                max_drive_force=veh.max_drive_force * k, max_drive_power=veh.max_drive_power * k
            )
        else:
            veh = veh.replace(c_rr=veh.c_rr * k)
    d = overrides.get("extra_steer_delay", 0.0)
    if not (_number(d) and veh.steer_delay + d >= 0):
        raise bad("extra_steer_delay", f"expected a delay in s (total >= 0), got {d!r}")
    if d:
        veh = veh.replace(steer_delay=veh.steer_delay + d)
    return veh


def vehicle_group(raw: LocatedDict, src_dir: FsPath, units: dict[str, str]) -> Group:
    """Every (nominal vehicle, simulated plant) pair of the ``vehicle`` and ``plant``
    sections, with their axes."""
    from pathbench.campaign.sections import referenced
    from pathbench.model.vehicle.params import VehicleParams, field_units
    from pathbench.model.vehicle_files import load_vehicle

    node = raw.get("vehicle", "e2o")
    if isinstance(node, str):
        node = located(raw, {"name": node})
        node.lines = {"name": raw.line_of("vehicle") or 0}
    if not isinstance(node, dict):
        raise error(
            "expected a preset name, a file or a mapping with 'name'", raw, "vehicle", key="vehicle"
        )
    vname = node.get("name", "e2o")
    if not isinstance(vname, str):
        raise error(
            f"expected a preset name or file, got {vname!r}", node, "name", key="vehicle.name"
        )
    spec = vname
    if (vname.endswith((".yaml", ".yml")) or "/" in vname) and (src_dir / vname).is_file():
        spec = str(src_dir / vname)
    try:
        base = load_vehicle(spec)
    except ConfigError as exc:
        pre = None if exc.file else "vehicle.name"
        raise referenced(exc, node, "name", "vehicle", pre) from None
    fu = field_units()
    valid = [fl.name for fl in dataclasses.fields(VehicleParams)] + list(VEHICLE_EXTRA)
    v_over = located(node, {k: v for k, v in node.items() if k != "name"})
    plant = raw.get("plant") or located(raw, {})
    for sect, mapping in (("vehicle", v_over), ("plant", plant)):
        if not isinstance(mapping, dict):
            raise error("expected a mapping", raw, sect, key=sect)
        for k in mapping:
            if k not in valid:
                raise error(
                    "unknown parameter", mapping, k, key=f"{sect}.{k}", hint=suggest(str(k), valid)
                )
            units[f"{sect}.{k}"] = VEHICLE_EXTRA[k][0] if k in VEHICLE_EXTRA else fu.get(k, "")
    out: Group = []
    plant_combos = list(combos(axes_of(plant, "plant")))
    for vc in combos(axes_of(v_over, "vehicle")):
        nominal = apply_overrides(base, vc, v_over, "vehicle")
        for pc in plant_combos:
            real = apply_overrides(nominal, pc, plant, "plant")
            ax = {
                "vehicle": base.name,
                **{f"vehicle.{k}": v for k, v in vc.items()},
                **{f"plant.{k}": v for k, v in pc.items()},
            }
            out.append((ax, {"vehicle": nominal, "plant": real}))
    return out
