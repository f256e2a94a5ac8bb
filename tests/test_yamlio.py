"""YAML loading: YAML 1.2 numbers, every YAML error as one located line."""

from __future__ import annotations

import subprocess
import sys

import pytest

from pathbench.core.errors import ConfigError
from pathbench.core.yamlio import loads, scalar


@pytest.mark.parametrize(
    ("text", "value"),
    [
        ("3e-4", 3e-4),
        ("1e3", 1000.0),
        ("3e0", 3.0),
        ("-2E+2", -200.0),
        ("+1e-3", 1e-3),
        (".5e1", 5.0),
        ("1.5e-2", 0.015),
        ("1.5", 1.5),
        ("3", 3),
        ("1_000", 1000),
    ],
)
def test_numbers_parse_as_yaml_1_2_and_python_do(text, value):
    got = loads(f"a: {text}")["a"]
    assert got == value and type(got) is type(value)
    assert scalar(text) == value  # the command line reads values the same way


@pytest.mark.parametrize("text", ['"3e-4"', "'1e3'", "e5", "1e0:3:3", "3e", "fast"])
def test_strings_stay_strings(text):
    assert isinstance(loads(f"a: {text}")["a"], str)


def test_campaign_and_cli_accept_exponents(tmp_path):
    from pathbench.campaign.schema import loads_campaign

    camp = loads_campaign(
        "courses: [straight]\nspeeds_kmh: [20]\ntrackers: {stanley: {k: 3e0}}\n"
        "estimator: ekf\nsensors: {gyro_bias: 3e-4}\n",
        file="x.yaml",
    )
    job = camp.jobs[0]
    assert job.spec["sensors"]["gyro_bias"] == pytest.approx(3e-4)
    assert job.spec["tracker"]["params"]["k"] == 3.0
    proc = subprocess.run(
        [sys.executable, "-m", "pathbench", "simulate", "-c", "straight", "-v", "20",
         "-t", "stanley", "--set", "k=3e0", "--estimator", "ekf",
         "--sensor", "gyro_bias=1e-3", "--sim", "duration_s=2e0", "--vset", "mass=9.05e2",
         "--road", "wind_force_n=1e2", "--speed-set", "kp=5e-1"],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    car = tmp_path / "car.yaml"
    car.write_text("base: e2o\nmass: 9.05e2\n")
    from pathbench.model.vehicle_files import load_vehicle

    assert load_vehicle(str(car)).mass == 905.0


@pytest.mark.parametrize(
    ("text", "line", "needle"),
    [
        ("a: 1\n\x00\x01\x02ÿþ garbage\n", 2, "unacceptable character #x0000"),  # reader
        ("a: 1\nb: 'open\n", 3, "invalid YAML"),  # scanner
        ("a: [1, 2\nb: 3\n", 2, "invalid YAML"),  # parser
        ("a: *nowhere\n", 1, "invalid YAML"),  # composer
        ("a: !!python/object:os.system x\n", 1, "could not determine a constructor"),
        ("a: 1\na: 2\n", 2, "duplicate key 'a'"),
    ],
)
def test_every_yaml_error_is_one_located_line(text, line, needle):
    with pytest.raises(ConfigError) as exc:
        loads(text, file="c.yaml")
    msg = str(exc.value)
    assert msg.startswith(f"c.yaml:{line}: ") and needle in msg
    assert "\n" not in msg


@pytest.mark.parametrize("command", ["validate", "run"])
def test_control_characters_exit_2_without_traceback(tmp_path, command):
    f = tmp_path / "bad.yaml"
    f.write_text("name: x\n\x00\x01\x02ÿþ garbage\n", encoding="utf-8")
    proc = subprocess.run(
        [sys.executable, "-m", "pathbench", command, str(f)],
        capture_output=True, text=True, timeout=120, cwd=tmp_path,
    )  # fmt: skip
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"pathbench: error: {f}:2: invalid YAML")
