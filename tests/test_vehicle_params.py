"""VehicleParams validation, presets and vehicle YAML files."""

from __future__ import annotations

import math

import pytest

from pathbench.core.config import ParamError
from pathbench.core.errors import ConfigError
from pathbench.model.vehicle.params import VEHICLES, VehicleParams
from pathbench.model.vehicle_files import load_vehicle


def test_validation():
    with pytest.raises(ParamError, match="mass"):
        VehicleParams(mass=-1.0)
    with pytest.raises(ParamError, match="wheelbase"):
        VehicleParams(lf=0.0, lr=0.0)
    with pytest.raises(ParamError, match="tire"):
        VehicleParams(tire="magic")  # type: ignore[arg-type]


def test_e2o_preset_figures():
    e2o = VEHICLES.get("e2o")
    assert e2o.wheelbase == pytest.approx(1.958)
    assert e2o.mass == pytest.approx(905.0)
    # turning radius 3.9 m at the outer front wheel (track 1.30 m)
    assert e2o.wheelbase / math.sin(e2o.max_steer) + e2o.track_width / 2 == pytest.approx(
        3.9, abs=1e-3
    )
    assert e2o.fz_front + e2o.fz_rear == pytest.approx(e2o.mass * 9.80665)


def test_vehicle_yaml_with_base(tmp_path):
    f = tmp_path / "heavy.yaml"
    f.write_text("base: e2o\nmass: 1085\ntire: linear\n")
    v = load_vehicle(str(f))
    assert v.mass == 1085.0 and v.tire == "linear" and v.lf == VEHICLES.get("e2o").lf
    assert v.name == "heavy"


@pytest.mark.parametrize(
    ("text", "line", "needle"),
    [
        ("base: e2o\nmas: 1000\n", 2, "mas: unknown parameter (did you mean 'mass'?)"),
        ("mass: heavy\n", 1, "mass: expected a number, got 'heavy'"),
        ("base: e3o\n", 1, "unknown vehicle 'e3o' (did you mean 'e2o'?)"),
        ("base: e2o\n\nmu: -0.5\n", 3, "mu: must be > 0"),
        ("- 1\n- 2\n", 1, "must be a mapping"),
        ("mass: [1\n", 1, "invalid YAML"),
        ("tire: pacejka\n", 1, "tire: expected one of linear, fiala"),
    ],
)
def test_vehicle_yaml_errors_name_file_line_and_key(tmp_path, text, line, needle):
    f = tmp_path / "bad.yaml"
    f.write_text(text)
    with pytest.raises(ConfigError) as exc:
        load_vehicle(str(f))
    msg = str(exc.value)
    assert msg.startswith(f"{f}:{line}: ") or (line == 1 and msg.startswith(f"{f}"))
    assert needle in msg


def test_unknown_preset():
    with pytest.raises(ConfigError, match="did you mean 'bmw320i'"):
        load_vehicle("bmw320")


def test_turning_radii_agree_with_the_manufacturers_figure():
    e2o = VEHICLES.get("e2o")
    # the manufacturer's 3.9 m is kerb to kerb (outer front wheel); the rear-axle centre's
    # kinematic radius is smaller: L / tan(δmax) (Rajamani §2.2, small-slip Ackermann)
    assert e2o.turning_radius == pytest.approx(3.9, abs=1e-3)
    assert e2o.rear_axle_turn_radius == pytest.approx(1.958 / math.tan(e2o.max_steer))
    assert e2o.rear_axle_turn_radius == pytest.approx(2.594, abs=1e-3)
    shown = {k: v for k, (v, _, _) in e2o.derived().items()}
    assert "min_turn_radius" not in shown and shown["turning_radius"] == e2o.turning_radius


def test_top_speed_is_where_full_power_meets_the_resistances():
    e2o = VEHICLES.get("e2o")
    v = e2o.top_speed
    drive = min(e2o.max_drive_force, e2o.max_drive_power / v)
    assert drive == pytest.approx(e2o.c_rr * e2o.mass * 9.80665 + e2o.drag_coeff * v * v)
    # power-limited with no rolling resistance: the cube root of P / c_d (closed form)
    bare = e2o.replace(c_rr=0.0)
    assert bare.top_speed == pytest.approx((e2o.max_drive_power / e2o.drag_coeff) ** (1 / 3))
    assert e2o.check_speed(0.99 * v) is None
    why = e2o.check_speed(1e9 / 3.6)
    assert "above the top speed of vehicle e2o" in why and f"{v * 3.6:.1f} km/h" in why
