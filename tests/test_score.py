"""Scoring recorded drives: equal to the simulated job's metrics, derived columns, bad files."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from pathbench.control.estimation import SensorSpec
from pathbench.control.speed.pid import PIDSpeed
from pathbench.control.trackers.base import TRACKERS
from pathbench.core.errors import ConfigError
from pathbench.model.courses import load_course
from pathbench.model.vehicle_files import load_vehicle
from pathbench.results.files import write_trace
from pathbench.sim.loop import SimSettings, closed_loop
from pathbench.sim.metrics import METRICS
from pathbench.studies.score import read_drive, score_drive

VEH = load_vehicle("e2o")


def run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "pathbench", *args], capture_output=True,
                          text=True, timeout=180)  # fmt: skip


def _sim(course: str, tracker: str, kmh: float, **kw):
    cls = TRACKERS.get(tracker)
    trk = cls(cls.Params(), VEH, 0.02)
    return closed_loop(load_course(course), VEH, trk, PIDSpeed(PIDSpeed.Params(), VEH), kmh / 3.6,
                    SimSettings(initial_offset=0.5), **kw)  # fmt: skip


def _same(a: float, b: float, tol: float) -> bool:
    return (math.isnan(a) and math.isnan(b)) or abs(a - b) <= tol * (1.0 + abs(b))


@pytest.mark.parametrize(
    ("course", "tracker", "kmh", "fmt", "ekf"),
    [
        ("lane_change", "stanley", 20.0, "parquet", False),
        ("circle", "pure_pursuit", 35.0, "csv", False),
        ("sinusoid", "lqr", 20.0, "parquet", True),
    ],
)
def test_exported_trace_scores_to_the_jobs_metrics(tmp_path, course, tracker, kmh, fmt, ekf):
    res = _sim(course, tracker, kmh, sensors=SensorSpec() if ekf else None, seed=4)
    assert res.status == "ok"
    f = tmp_path / f"drive.{fmt}"
    if fmt == "parquet":
        write_trace(f, res.trace)
    else:  # full precision text
        res.trace.to_pandas().to_csv(f, index=False, float_format="%.17g")
    scored = score_drive(f, load_course(course))
    for name in METRICS.names():
        a, b = scored.metrics[name], res.metrics[name]
        assert _same(a, b, 1e-9), (name, a, b)
    np.testing.assert_array_equal(scored.trace["cte"], res.trace["cte"])


def test_minimal_drive_derives_speed_and_accelerations(tmp_path):
    """Only t, x, y, yaw: cte is recomputed exactly; speed, yaw rate and lateral
    acceleration come from differences of the positions and are close to the truth."""
    res = _sim("circle", "stanley", 20.0)
    df = res.trace.to_pandas()[["t", "x", "y", "yaw"]]
    f = tmp_path / "minimal.csv"
    df.to_csv(f, index=False, float_format="%.17g")
    sc = score_drive(f, load_course("circle"), speed_kmh=20.0)
    np.testing.assert_array_equal(sc.trace["cte"], res.trace["cte"])
    m, ref = sc.metrics, res.metrics
    assert m["rms_cte"] == ref["rms_cte"]
    inner = slice(5, -5)
    v_err = np.abs(sc.trace["v"][inner] - res.trace["v"][inner])
    assert float(np.max(v_err)) < 0.02
    assert m["max_lat_accel"] == pytest.approx(ref["max_lat_accel"], rel=0.05)
    assert m["lat_accel_p95"] == pytest.approx(ref["lat_accel_p95"], rel=0.02)
    assert m["rms_speed_error"] == pytest.approx(ref["rms_speed_error"], abs=0.01)
    # no steering, throttle or timing columns: those metrics are unknown, not zero
    for name in ("rms_steer_rate", "steer_reversal_rate", "throttle_activity", "ctrl_ms_mean"):
        assert math.isnan(m[name]), name
    assert m["completion"] == 1.0


def _write(tmp_path: Path, name: str, text: str) -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def _rows(n: int = 20, dx: float = 0.0, t=None) -> str:
    t = t if t is not None else [0.1 * i for i in range(n)]
    return "".join(f"{ti},{dx + 0.5 * i},0.0,0.0\n" for i, ti in enumerate(t))


@pytest.mark.parametrize(
    ("text", "expect"),
    [
        ("t,x,y,heading\n" + _rows(), "missing column yaw (found: t, x, y"),
        ("t,x,y\n" + "".join(f"{i},{i},0\n" for i in range(20)), "missing column yaw"),
        ("t,x,y,yaw\n" + _rows(t=[0.1 * i for i in range(10)] + [0.5] + [0.1 * i for i in
         range(11, 20)]), ":12: line 12: time does not increase (t = 0.5 s after 0.9 s)"),
        ("t,x,y,yaw\n" + _rows(5) + "0.5,nan,0,0\n" + _rows(14).replace("0.0,", "9,", 0),
         ":7: line 7: column 'x' is nan"),
        ("t,x,y,yaw\n" + _rows(5) + "0.5,fast,0,0\n", ":7: line 7: expected numbers"),
        ("t,x,y,yaw\n" + _rows(5), "need at least 10 samples, got 5"),
        ("t,x,y,yaw\n" + _rows(40, dx=1000.0), "the drive does not overlap the course "
         "'straight': 0 % of its samples are within 5 m"),
    ],
)  # fmt: skip
def test_bad_drive_files(tmp_path, text, expect):
    f = _write(tmp_path, "drive.csv", text)
    with pytest.raises(ConfigError) as info:
        score_drive(f, load_course("straight"))
    msg = str(info.value)
    assert msg.startswith(str(f)), msg
    assert expect in msg, msg


def test_bad_drive_on_the_command_line(tmp_path):
    f = _write(tmp_path, "drive.csv", "t,x,y,yaw\n" + _rows(40, dx=1000.0))
    r = run("score", str(f), "--course", "straight")
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "does not overlap" in lines[0]
    assert "course starts at (0, 0)" in lines[0]
    assert "Traceback" not in r.stderr


def test_parquet_drive_with_nan_names_the_row(tmp_path):
    df = pd.DataFrame({"t": np.arange(20) * 0.1, "x": np.arange(20.0), "y": 0.0, "yaw": 0.0})
    df.loc[13, "yaw"] = np.nan
    f = tmp_path / "d.parquet"
    df.to_parquet(f)
    with pytest.raises(ConfigError, match=r"row 13: column 'yaw' is nan"):
        read_drive(f)


def test_score_appends_to_a_results_folder(tmp_path):
    camp = _write(tmp_path, "c.yaml", "courses: [lane_change]\nspeeds_kmh: [20]\n"
                  "trackers: {stanley: {k: [1.0, 2.5]}}\n")  # fmt: skip
    out = tmp_path / "res"
    assert run("run", str(camp), "--out", str(out), "-j", "1", "--quiet").returncode == 0
    drive = tmp_path / "car.parquet"
    assert run("simulate", "-c", "lane_change", "-v", "20", "-t", "pid", "--out",
               str(drive)).returncode == 0  # fmt: skip
    r = run("score", str(drive), "-c", "lane_change", "--results", str(out), "--label", "car")
    assert r.returncode == 0, r.stderr
    df = pd.read_parquet(out / "metrics.parquet")
    assert len(df) == 3
    ext = df[df["source"] == "external"]
    assert list(ext["tracker"]) == ["car"] and list(ext["speed_kmh"]) == [20.0]
    # scoring again replaces the record; a resumed run keeps the external drive
    assert run("score", str(drive), "-c", "lane_change", "--results", str(out),
               "--label", "car").returncode == 0  # fmt: skip
    assert run("run", str(camp), "--out", str(out), "-j", "1", "--quiet").returncode == 0
    df2 = pd.read_parquet(out / "metrics.parquet")
    assert len(df2) == 3 and (df2["source"] == "external").sum() == 1
    rep = run("report", str(out))
    assert rep.returncode == 0, rep.stderr
    assert "car" in (out / "report" / "report.md").read_text()
    bad = run("score", str(drive), "-c", "lane_change", "--results", str(tmp_path / "nope"))
    assert bad.returncode == 2 and "not a results folder" in bad.stderr


def test_columns_under_other_names(tmp_path):
    """A log with its own names (time, east, north, psi in degrees) scores like the trace."""
    res = _sim("lane_change", "stanley", 20.0)
    df = res.trace.to_pandas()[["t", "x", "y", "yaw"]].copy()
    df["yaw"] = np.degrees(df["yaw"])
    df.columns = ["Time", "east", "north", "psi"]
    f = tmp_path / "log.csv"
    df.to_csv(f, index=False, float_format="%.17g")
    cols = {"t": "time", "x": "east", "y": "north", "yaw": "psi"}
    sc = score_drive(f, load_course("lane_change"), yaw_deg=True, columns=cols)
    assert sc.metrics["rms_cte"] == pytest.approx(res.metrics["rms_cte"], rel=1e-12)
    assert sc.metrics["rms_heading_err"] == pytest.approx(res.metrics["rms_heading_err"], rel=1e-9)
    with pytest.raises(ConfigError, match=r"no column 'psii' .*did you mean 'psi'"):
        score_drive(f, load_course("lane_change"), columns={**cols, "yaw": "psii"})
    with pytest.raises(ConfigError, match=r"unknown trace column 'yew' \(did you mean 'yaw'"):
        score_drive(f, load_course("lane_change"), columns={"yew": "psi"})
    r = run("score", str(f), "-c", "lane_change", "--yaw-deg", "--column", "t=time",
            "--column", "x=east", "--column", "y=north", "--column", "yaw=psi")  # fmt: skip
    assert r.returncode == 0, r.stderr
    assert "rms_cte" in r.stdout
