"""Units live in one place: the ``unit`` key of a field's metadata (``core/config.py``).

Every documented field of every registered component's ``Params`` and of every settings
dataclass carries one, its doc carries none, and what ``pathbench list``, ``validate``, the
campaign reference and ``metrics.parquet`` show is that one value.
"""

from __future__ import annotations

import dataclasses
import importlib
import os
import pkgutil
import re
import subprocess
import sys
import typing
from pathlib import Path

import pyarrow.parquet as pq
import pytest

import pathbench
from pathbench.core.config import field_unit

#: a unit written into the text, as docs once ended: "cross-track gain [1/s]"
TRAILING_UNIT = re.compile(r"\[[^\[\]]*\]\s*$")


def _registered() -> dict[str, type]:
    from pathbench.control.speed import SPEED_CONTROLLERS
    from pathbench.control.speed.profiles import PROFILES
    from pathbench.control.trackers import TRACKERS
    from pathbench.model.courses import COURSES

    out = {}
    for reg in (TRACKERS, SPEED_CONTROLLERS, PROFILES, COURSES):
        for name, cls in reg.items():
            if dataclasses.is_dataclass(getattr(cls, "Params", None)):
                out[f"{reg.kind} {name}"] = cls.Params
    return out


def _package_dataclasses() -> dict[str, type]:
    """Every dataclass of the package (nested ones too) with a documented field."""
    out: dict[str, type] = {}

    def visit(obj: type, qual: str) -> None:
        if dataclasses.is_dataclass(obj) and any("doc" in f.metadata for f in
                                                 dataclasses.fields(obj)):  # fmt: skip
            out[qual] = obj
        for k, v in vars(obj).items():
            if isinstance(v, type) and v.__module__ == obj.__module__ and v is not obj:
                visit(v, f"{qual}.{k}")

    for info in pkgutil.walk_packages(pathbench.__path__, "pathbench."):
        if info.name.endswith("__main__"):
            continue
        mod = importlib.import_module(info.name)
        for k, v in vars(mod).items():
            if isinstance(v, type) and v.__module__ == mod.__name__:
                visit(v, f"{mod.__name__}.{k}")
    return out


def _documented() -> dict[str, type]:
    return {**_package_dataclasses(), **_registered()}


def _is_number(tp: typing.Any) -> bool:
    """A float or int field (optional, or a tuple of them): a quantity, so it has a unit."""
    if typing.get_origin(tp) is typing.Literal:
        return False
    args = typing.get_args(tp)
    if args:
        return any(_is_number(a) for a in args if a is not type(None) and a is not Ellipsis)
    return tp in (float, int)


def test_the_walk_finds_the_settings_and_the_components():
    found = set(_documented().values())
    from pathbench.control.estimation import SensorSpec
    from pathbench.control.trackers.stanley import Stanley
    from pathbench.model.disturbances import RoadSpec
    from pathbench.model.noise import NoiseSpec
    from pathbench.model.vehicle.params import VehicleParams
    from pathbench.sim.settings import SimSettings
    from pathbench.studies.optimiser import Objective, TuneSettings

    wanted = {SimSettings, NoiseSpec, RoadSpec, SensorSpec, VehicleParams, Objective,
              TuneSettings, Stanley.Params}  # fmt: skip
    assert wanted <= found
    assert len(found) >= 25  # 6 trackers, 2 speed controllers, 9 course kinds, profiles, …


@pytest.mark.parametrize(("where", "cls"), sorted(_documented().items()))
def test_every_documented_field_has_a_unit_in_its_metadata_and_none_in_its_doc(where, cls):
    hints = typing.get_type_hints(cls)
    for f in dataclasses.fields(cls):
        if "doc" not in f.metadata:
            continue
        name = f"{where}.{f.name}"
        assert "unit" in f.metadata, f"{name}: no metadata['unit']"
        unit, doc = f.metadata["unit"], f.metadata["doc"]
        assert not TRAILING_UNIT.search(doc), f"{name}: a unit in the doc {doc!r}"
        assert doc and doc == doc.strip(), f"{name}: doc {doc!r}"
        # "-" is a dimensionless number, "" a field that is not a quantity (a name, a flag)
        if _is_number(hints[f.name]):
            assert unit, f"{name}: a number needs a unit ('-' if dimensionless)"
        else:
            assert unit == "", f"{name}: {hints[f.name]} is not a quantity, got unit {unit!r}"
        assert field_unit(cls, f.name) == unit


def test_field_unit_reads_only_the_metadata():
    @dataclasses.dataclass(frozen=True)
    class Old:
        k: float = dataclasses.field(default=1.0, metadata={"doc": "gain [1/s]"})
        g: float = dataclasses.field(default=1.0, metadata={"doc": "gain", "unit": "rad/m"})

    assert field_unit(Old, "k") == ""  # a unit in the text is text, not a unit
    assert field_unit(Old, "g") == "rad/m"
    assert field_unit(Old, "nope") == ""
    import pathbench.core.config as config

    assert not hasattr(config, "doc_unit")


def _cli(*args: str) -> str:
    env = {**os.environ, "COLUMNS": "250"}
    proc = subprocess.run([sys.executable, "-m", "pathbench", *args], capture_output=True,
                          text=True, timeout=120, env=env, check=True)  # fmt: skip
    return proc.stdout


def test_list_validate_reference_and_metrics_show_the_same_unit(tmp_path: Path):
    """Stanley's ``k`` is in 1/s and MPC's ``horizon`` is a dimensionless count: the same
    in field_unit, ``pathbench list trackers``, ``validate``, the reference and Parquet."""
    from pathbench.campaign.reference import campaign_reference
    from pathbench.campaign.schema import load_campaign
    from pathbench.control.trackers import TRACKERS
    from pathbench.execution.runner import run_campaign

    stanley, mpc = TRACKERS.get("stanley").Params, TRACKERS.get("mpc").Params
    assert (field_unit(stanley, "k"), field_unit(stanley, "k_soft")) == ("1/s", "m/s")
    assert field_unit(mpc, "horizon") == "-"

    listing = _cli("list", "trackers")
    assert "k=2.5 [1/s], k_soft=1 [m/s], k_yaw=0 [s]" in listing
    assert "horizon=20," in listing  # no unit shown for a count
    study = _cli("validate", "campaigns/compare_smoke.yaml")  # a study: its gains' ranges
    assert "k 0.25–25 1/s, k_yaw 0–1 s" in study

    page = campaign_reference()
    stanley_part = page[page.index("### `stanley`") :]
    assert "| `k` | float | 2.5 | 1/s | cross-track gain (tuned in 0.25–25, log) |" in stanley_part
    assert "| `horizon` | int | 20 | - | prediction steps N |" in page

    camp_file = tmp_path / "c.yaml"
    camp_file.write_text("name: units\ncourses: [{kind: straight, length: 20}]\n"
                         "speeds_kmh: [10]\ntrackers: {stanley: {k: [2.0]}}\n")  # fmt: skip
    camp = load_campaign(camp_file)
    assert camp.units["tracker.k"] == "1/s" and camp.units["sim.dt"] == "s"
    row = next(ln for ln in _cli("validate", str(camp_file)).splitlines() if "tracker.k " in ln)
    assert [c.strip() for c in row.split("│")[1:-1]] == ["tracker.k", "1", "2", "1/s"]

    run_campaign(camp, tmp_path / "r", executor="serial")
    schema = pq.read_schema(tmp_path / "r" / "metrics.parquet")
    assert schema.field("tracker.k").metadata[b"unit"] == b"1/s"
    assert schema.field("tracker.k_soft").metadata[b"unit"] == b"m/s"
