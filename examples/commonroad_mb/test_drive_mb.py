"""The example loop on CommonRoad's multi-body model: its drive scores back through
``pathbench score`` as a drive of any car would, and it tracks as pathbench's own run of
the same plant does (``sim: {model: commonroad_mb}``: the same model behind pathbench's
actuators instead of this loop's).

Run it with ``pytest`` in this folder; it takes about ten seconds.
"""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("vehiclemodels")

from drive_mb import drive, write_csv

from pathbench.model.courses import load_course
from pathbench.sim.loop import simulate
from pathbench.sim.runspec import RunSpec
from pathbench.studies.score import score_drive

HERE = Path(__file__).resolve().parent


@pytest.fixture(scope="module")
def drive_csv(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("mb") / "drive.csv"
    write_csv(drive("stanley", "lane_change", 30.0), out)
    return out


def test_the_drive_scores_back_through_pathbench_score(drive_csv: Path) -> None:
    """The command the example's docstring gives: one table, the course completed."""
    cmd = [
        sys.executable,
        "-m",
        "pathbench",
        "score",
        str(drive_csv),
        "--course",
        "lane_change",
        "--speed-kmh",
        "30",
    ]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert "end of course reached" in proc.stdout
    printed = float(re.search(r"rms_cte\s*│\s*([0-9.e-]+)", proc.stdout).group(1))
    res = score_drive(drive_csv, load_course("lane_change"), speed_kmh=30)
    assert printed == pytest.approx(res.metrics["rms_cte"], rel=0.01)  # printed to 2 digits
    assert res.metrics["completion"] == 1.0


def test_it_tracks_as_pathbench_s_own_run_of_the_same_plant(drive_csv: Path) -> None:
    """This loop's actuators (the angle reached within one control period, the force from
    the throttle at once) against pathbench's (steering delay and lag, the powertrain's
    lag): the same tracker on the same CommonRoad model tracks the lane change within 10 %
    RMS cte and max |cte| of each other, both well inside a centimetre or two."""
    mine = score_drive(drive_csv, load_course("lane_change"), speed_kmh=30).metrics
    spec = RunSpec.create(
        course="lane_change",
        speed_kmh=30,
        tracker="stanley",
        vehicle="bmw320i",
        sim={"model": "commonroad_mb", "commonroad_vehicle": 2},
    )
    theirs = simulate(spec).metrics
    for m in ("rms_cte", "max_abs_cte"):
        assert mine[m] == pytest.approx(theirs[m], rel=0.10), m
    assert mine["max_abs_cte"] < 0.03
    assert mine["rms_speed_error"] < 0.1  # [m/s]: the PID holds 30 km/h on this car
