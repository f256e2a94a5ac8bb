"""The campaign YAML reference, generated from the code (``docs/reference/campaign.md``).

Every setting a campaign takes is a field of a frozen dataclass — a section's settings
(:class:`~pathbench.sim.settings.SimSettings`, :class:`~pathbench.model.noise.NoiseSpec`,
:class:`~pathbench.model.disturbances.RoadSpec`,
:class:`~pathbench.control.estimation.SensorSpec`,
:class:`~pathbench.model.vehicle.params.VehicleParams`) or a registered component's
``Params`` (trackers, speed controllers, speed profiles, course kinds). This module writes
one table per dataclass from its fields: name, type, default, unit and meaning, all read
from the field and its metadata, so the reference cannot drift from what loading accepts.
``tools/make_docs.py`` writes the page; ``tests/test_docs.py`` checks the committed page
equals it.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

from pathbench.core.config import describe, field_unit


def _cell(v: Any) -> str:
    text = "" if v is None else str(v)
    for ch in "|[]":  # table cells; brackets would read as links
        text = text.replace(ch, "\\" + ch)
    return text.replace("\n", " ")


def _default(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:g}"
    if isinstance(v, tuple | list) and not v:
        return "[]"
    if v == "":
        return '`""`'
    return f"`{v}`" if isinstance(v, str) and v != "(required)" else str(v)


def fields_table(cls: type, degrees: dict[str, str] | None = None) -> list[str]:
    """A markdown table of the fields of the dataclass *cls*; *degrees* maps a YAML key given
    in degrees to the field (in radians) it sets, e.g. ``{"bank_deg": "bank"}``."""
    in_deg = {field: key for key, field in (degrees or {}).items()}
    rows = ["| key | type | default | unit | meaning |", "|---|---|---|---|---|"]
    for name, tname, default, doc in describe(cls):
        unit = field_unit(cls, name)
        if name in in_deg:  # the YAML key is in degrees (converted once, at the edge)
            name, unit = in_deg[name], "deg"
            default = math.degrees(default) if isinstance(default, float) else default
        meaning = doc
        field = in_deg.get(name, name)
        tune = next(
            (f.metadata.get("tune") for f in dataclasses.fields(cls) if f.name in (name, field)),
            None,
        )
        if tune:
            scale = tune[2] if len(tune) > 2 else "linear"
            meaning += f" (tuned in {tune[0]:g}–{tune[1]:g}, {scale})"
        rows.append(
            f"| `{name}` | {_cell(tname)} | {_cell(_default(default))} | "
            f"{_cell(unit) or '–'} | {_cell(meaning)} |"
        )
    return rows


def _registry(title: str, key: str, registry: Any) -> list[str]:
    out = [f"## {title}", "", f"Under `{key}`, by name; each name's parameters:", ""]
    for name, cls in registry.items():
        doc = (cls.__doc__ or "").strip().splitlines()
        out += [f"### `{name}`", "", doc[0] if doc else "", ""]
        params = getattr(cls, "Params", None)
        out += (
            fields_table(params) if params and dataclasses.fields(params) else ["(no parameters)"]
        ) + [""]
    return out


def campaign_reference() -> str:
    """The page: the sections' settings, then every registered component's parameters."""
    from pathbench.campaign.sections import ROAD_DEG_KEYS, SIM_DEG_KEYS
    from pathbench.control.estimation import SensorSpec
    from pathbench.control.speed import SPEED_CONTROLLERS
    from pathbench.control.speed.profiles import PROFILES
    from pathbench.control.trackers import TRACKERS
    from pathbench.model.courses import COURSES
    from pathbench.model.disturbances import RoadSpec
    from pathbench.model.noise import NoiseSpec
    from pathbench.model.vehicle.params import VehicleParams
    from pathbench.sim.settings import SimSettings

    out = [
        "# Campaign YAML reference",
        "",
        "Generated from the code by `tools/make_docs.py` (do not edit): every key a campaign "
        "takes, with its type, default, unit and meaning. Any scalar may be swept (a list, "
        "or `{linspace: [lo, hi, n]}`); units are SI but where a key's name says otherwise "
        "(`speeds_kmh`, `*_deg`); `-` is a dimensionless number, `–` a key that is not a "
        "quantity. The campaigns guide explains how the sections combine.",
        "",
    ]
    sections = (
        ("Simulation settings", "sim", SimSettings, SIM_DEG_KEYS),
        ("Noise on the true state", "noise", NoiseSpec, None),
        ("Road disturbances", "road", RoadSpec, ROAD_DEG_KEYS),
        ("Sensors of the EKF", "sensors", SensorSpec, None),
        ("Vehicle fields", "vehicle / plant", VehicleParams, None),
    )
    for title, key, cls, deg in sections:
        out += [f"## {title}", "", f"Under `{key}`:", "", *fields_table(cls, deg), ""]
    out += _registry("Trackers", "trackers", TRACKERS)
    out += _registry("Speed controllers", "speed_controller", SPEED_CONTROLLERS)
    out += _registry("Speed profiles", "speed_profile", PROFILES)
    out += _registry("Course kinds", "courses (a mapping with `kind:`)", COURSES)
    return "\n".join(out).rstrip() + "\n"
