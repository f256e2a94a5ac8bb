"""The command line: real processes, real exit codes, one-line errors."""

from __future__ import annotations

import math
import re
import subprocess
import sys

import pyarrow.parquet as pq
import pytest

from pathbench.vehicle.params import VEHICLES


def pb(*args, check=None):
    proc = subprocess.run(
        [sys.executable, "-m", "pathbench", *args], capture_output=True, text=True, timeout=120
    )
    if check is not None:
        assert proc.returncode == check, proc.stdout + proc.stderr
    return proc


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (
            ["simulate", "-c", "circle", "-v", "20", "-t", "stanly"],
            "unknown tracker 'stanly' (did you mean 'stanley'?)",
        ),
        (
            ["simulate", "-c", "circel", "-v", "20", "-t", "stanley"],
            "unknown course 'circel' (did you mean 'circle'?)",
        ),
        (
            ["simulate", "-c", "circle", "-v", "20", "-t", "stanley", "--set", "kk=2"],
            "trackers.stanley.kk: unknown parameter (did you mean 'k'?)",
        ),
        (
            ["simulate", "-c", "circle", "-v", "20", "-t", "stanley", "--vset", "mas=900"],
            "--vset.mas: unknown parameter (did you mean 'mass'?)",
        ),
        (
            ["simulate", "-c", "circle", "-v", "20", "-t", "stanley", "--vehicle", "e20"],
            "unknown vehicle 'e20' (did you mean 'e2o'?)",
        ),
        (
            ["simulate", "-c", "circle", "-v", "20", "-t", "stanley", "--set", "k=fast"],
            "trackers.stanley.k: expected a number, got 'fast'",
        ),
        (
            ["simulate", "-c", "circle", "-v", "20", "-t", "stanley", "--sim", "control_hz=33"],
            "--sim.control_hz: the period 1/33 s must be a whole multiple of dt",
        ),
        (["vehicle", "show", "bmw"], "unknown vehicle 'bmw'"),
        (["list", "trackerz"], "cannot list 'trackerz' (did you mean 'trackers'?)"),
    ],
)
def test_bad_input_is_one_line_exit_2(args, needle):
    proc = pb(*args, check=2)
    err = proc.stderr.strip()
    assert "Traceback" not in proc.stderr
    assert len(err.splitlines()) == 1, err
    assert needle in err


def test_bad_vehicle_file_names_file_and_line(tmp_path):
    f = tmp_path / "car.yaml"
    f.write_text("base: e2o\nmass: 950\ncornering: 3\n")
    proc = pb("vehicle", "show", str(f), check=2)
    assert f"{f}:3: cornering: unknown parameter" in proc.stderr


def test_debug_shows_traceback():
    proc = pb("--debug", "list", "trackerz", check=2)
    assert "Traceback" in proc.stderr


def test_simulate_writes_trace_and_plot(tmp_path):
    out, png = tmp_path / "t.parquet", tmp_path / "t.png"
    proc = pb(
        "simulate",
        "-c",
        "lane_change",
        "-v",
        "35",
        "-t",
        "pure_pursuit",
        "--set",
        "k=0.5",
        "--out",
        str(out),
        "--plot",
        str(png),
        check=0,
    )
    assert "rms_cte" in proc.stdout and "ok" in proc.stdout
    tbl = pq.read_table(out)
    assert tbl.num_rows > 100
    # no steps/s: one short run's rate holds its warm-up; the steps and simulated time
    assert "steps/s" not in proc.stdout
    line = next(ln for ln in proc.stdout.splitlines() if "job id" in ln)
    m = re.fullmatch(r"([\d,]+) steps of 0\.01 s \(([\d.]+) s simulated\); job id [0-9a-f]{12} "
                     r"\(the same run in a campaign has this id\)", line)  # fmt: skip
    assert m, line
    steps, t_last = int(m[1].replace(",", "")), tbl.column("t").to_pylist()[-1]
    assert float(m[2]) == pytest.approx(steps * 0.01)
    assert t_last <= steps * 0.01 <= t_last + 0.02 + 1e-9  # the last sample's control period
    assert tbl.schema.field("cte").metadata[b"unit"] == b"m"
    assert tbl.schema.field("steer").metadata[b"unit"] == b"rad"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_step_steer_cli_matches_textbook_gain(tmp_path):
    out = tmp_path / "ss.parquet"
    pb(
        "vehicle",
        "step-steer",
        "e2o",
        "--speed-kmh",
        "50",
        "--steer-deg",
        "1",
        "--duration",
        "10",
        "--tire",
        "linear",
        "--ideal-steer",
        "--out",
        str(out),
        check=0,
    )
    tbl = pq.read_table(out)
    assert set(tbl.column_names) >= {
        "t",
        "x",
        "y",
        "yaw",
        "vx",
        "vy",
        "yaw_rate",
        "steer",
        "lat_accel",
    }
    assert tbl.schema.field("yaw_rate").metadata[b"unit"] == b"rad/s"
    r = tbl.column("yaw_rate").to_pylist()[-1]
    veh = VEHICLES.get("e2o")
    v = 50 / 3.6
    theory = v / (veh.wheelbase + veh.understeer_gradient * v * v)
    assert r / math.radians(1) == pytest.approx(theory, rel=5e-3)


def test_listings_and_show():
    assert "pure_pursuit" in pb("list", "trackers", check=0).stdout
    assert "sinusoid" in pb("list", "courses", check=0).stdout
    assert "rms_cte" in pb("list", "metrics", check=0).stdout
    vehicles = pb("list", "vehicles", check=0).stdout
    assert "bmw320i" in vehicles
    assert "┃ mass [kg] ┃ wheelbase [m] ┃ K_us [rad/(m/s^2)] ┃" in vehicles  # units kept
    show = pb("vehicle", "show", "e2o", check=0).stdout
    assert "understeer_gradient" in show and "characteristic_speed" in show
    from pathbench import __version__

    assert f"pathbench {__version__}" in pb("--version", check=0).stdout


def test_tables_in_a_log_are_never_wrapped():
    """Without a terminal a table is printed at full width: one line per row (rich wrapped
    it at 80 columns, each tracker over 2-5 lines)."""
    from pathbench.trackers import TRACKERS

    text = pb("list", "trackers", check=0).stdout
    rows = [ln for ln in text.splitlines() if ln.startswith("│")]
    assert [r.split("│")[1].strip() for r in rows] == sorted(TRACKERS.names())
    assert max(len(r) for r in rows) > 100  # wider than 80 columns, so it could wrap
    assert "max_iter=100 │" in next(r for r in rows if r.startswith("│ mpc "))
