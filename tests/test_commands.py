"""The commands as a user meets them: file permissions, progress in a log, help texts, located
errors for bad input, the demo, tune and score outputs (first found on a fresh clone, issue 11)."""

from __future__ import annotations

import csv
import os
import re
import stat
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest

from pathbench.campaign.schema import loads_campaign
from pathbench.core.errors import ConfigError
from pathbench.execution.runner import run_campaign

ROOT = Path(__file__).parent.parent


def pb(*args, cwd=None, check=None, timeout=300):
    proc = subprocess.run(
        [sys.executable, "-m", "pathbench", *args],
        capture_output=True, text=True, timeout=timeout, cwd=cwd,
    )  # fmt: skip
    if check is not None:
        assert proc.returncode == check, proc.stdout + proc.stderr
    return proc


def one_line_error(proc) -> str:
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert "Traceback" not in proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    return lines[0]


TINY = """\
name: tiny
courses: [{kind: straight, name: short, length: 30}]
speeds_kmh: [20]
trackers:
  stanley: {k: [1.0, 2.0]}
"""


# 1 --------------------------------------------------------------------------- demo
def test_demo_writes_every_trackers_statistics(tmp_path):
    """MPC adds solver_fallbacks/solver_failures: the demo crashed writing metrics.csv."""
    out = tmp_path / "demo"
    proc = pb("demo", "--out", str(out), "--courses", "straight", "--speeds-kmh", "35", check=0)
    assert "6 runs" in proc.stdout
    with open(out / "metrics.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert {r["tracker"] for r in rows} == {"pure_pursuit", "stanley", "pid", "lqr", "mpc",
                                            "rear_wheel_feedback"}  # fmt: skip
    from pathbench.sim.metrics import METRICS

    assert set(METRICS.names()) | {"solver_fallbacks", "solver_failures"} <= set(rows[0])
    mpc = next(r for r in rows if r["tracker"] == "mpc")
    assert float(mpc["solver_failures"]) == 0.0 and rows[0]["solver_failures"] in ("", "0.0")
    assert (out / "cte_grid.png").read_bytes()[:4] == b"\x89PNG"


# 4 --------------------------------------------------------------------------- file modes
@pytest.mark.parametrize("umask", [0o022, 0o077])
def test_output_files_respect_the_umask(tmp_path, umask):
    old = os.umask(umask)
    try:
        res = tmp_path / "res"
        run_campaign(loads_campaign(TINY, file="tiny.yaml"), res, executor="serial")
        from pathbench.report.build import build_report

        build_report(res, fmt="both")
        files = [*res.glob("records/*.parquet"), *res.glob("traces/*.parquet"),
                 res / "metrics.parquet", res / "manifest.json", res / "campaign.yaml",
                 res / "report" / "report.md", res / "report" / "report.html"]  # fmt: skip
    finally:
        os.umask(old)
    want = 0o666 & ~umask
    for f in files:
        assert stat.S_IMODE(f.stat().st_mode) == want, f


def test_simulate_out_is_readable_by_others(tmp_path):
    out = tmp_path / "t.parquet"
    pb("simulate", "-c", "straight", "-v", "20", "-t", "stanley", "--sim", "duration_s=1",
       "--out", str(out), check=0)  # fmt: skip
    assert stat.S_IMODE(out.stat().st_mode) == 0o666 & ~_umask()


def _umask() -> int:
    m = os.umask(0o022)
    os.umask(m)
    return m


# 6 --------------------------------------------------------------------------- progress in a log
def test_progress_without_a_terminal_is_plain_complete_lines(tmp_path):
    camp = tmp_path / "c.yaml"
    camp.write_text(TINY)
    proc = pb("run", str(camp), "--out", str(tmp_path / "r"), "-j", "1", check=0)
    lines = proc.stdout.splitlines()
    assert "starting 1 worker for 2 jobs" in lines  # said at once, before any job ends
    prog = [ln for ln in lines if ln.startswith("running:")]
    assert prog and prog[-1].startswith("running: 2/2 jobs (100 %) · ok 2 · diverged 0")
    whole = re.compile(r"running: \d/2 jobs \(\d+ %\) · ok \d · diverged 0 · timeout 0 · "
                       r"failed 0 · [\d.]+ s elapsed( · [\d.]+ jobs/s)?"
                       r"( · eta \S+ \S+| · done)?")  # fmt: skip
    assert all(whole.fullmatch(ln) for ln in prog), prog
    assert prog[-1].endswith(" · done")
    assert "running ━" not in proc.stdout and "…" not in proc.stdout  # no bar, nothing cut
    assert all(ln.startswith("running: ") for ln in lines if ln.startswith("running"))
    assert f"{tmp_path / 'r'}: 2 run, 0 already done" in lines


# 7 --------------------------------------------------------------------------- help
def test_help_keeps_units_and_flags_take_no_value():
    sim = pb("simulate", "--help", check=0).stdout
    assert "Reference speed [km/h]." in sim
    step = pb("vehicle", "step-steer", "--help", check=0).stdout
    assert "Road-wheel steer step [deg]." in step and "Duration [s]." in step
    assert "<bool>" not in step and "<bool>" not in sim
    flag = next(ln for ln in step.splitlines() if "--ideal-steer" in ln)
    assert flag.split()[1] != "BOOLEAN"  # the next word is its help, not a value placeholder


# 8 --------------------------------------------------------------------------- --only values
def test_only_value_that_matches_no_job_is_an_error(tmp_path):
    camp = tmp_path / "c.yaml"
    camp.write_text(TINY)
    err = one_line_error(pb("run", str(camp), "--out", str(tmp_path / "r"),
                            "--only", "tracker=stanly"))  # fmt: skip
    assert err.endswith("--only: no job has tracker=stanly (did you mean 'stanley'?)")
    err = one_line_error(pb("run", str(camp), "--only", "speed_kmh=21"))
    assert err.endswith("--only: no job has speed_kmh=21 (known: 20)")
    assert not (tmp_path / "r").exists()


# 10 -------------------------------------------------------------------------- one name for bank
def test_road_bank_in_degrees_on_the_command_line_as_in_campaigns(tmp_path):
    args = ["simulate", "-c", "straight", "-v", "20", "-t", "stanley", "--sim", "duration_s=3"]
    err = one_line_error(pb(*args, "--road", "bank=0.03"))
    assert "--road: unknown key 'bank' (give bank_deg=… in degrees" in err
    out = tmp_path / "t.parquet"
    pb(*args, "--road", "bank_deg=2", "--out", str(out), check=0)
    camp = loads_campaign(
        "courses: [straight]\nspeeds_kmh: [20]\ntrackers: {stanley: {}}\n"
        "sim: {duration_s: 3}\nroad: {bank_deg: 2}\n",
        file="x.yaml",
    )
    from pathbench.campaign.job import execute

    job = execute(camp.jobs[0])
    cli_cte = pq.read_table(out).column("cte").to_numpy()
    assert np.allclose(cli_cte, job.trace["cte"], atol=1e-6)
    assert abs(cli_cte).max() > 1e-3  # the bank pushes the car: the setting is in effect


# 12 -------------------------------------------------------------------------- top speed
def test_speeds_above_the_top_speed_are_refused(tmp_path):
    err = one_line_error(pb("simulate", "-c", "straight", "-v", "1e9", "-t", "stanley"))
    assert "--speed-kmh: 1e+09 km/h is above the top speed of vehicle e2o, 120.8 km/h" in err
    with pytest.raises(ConfigError, match=r"^x.yaml:3: speeds_kmh: 200 km/h is above the top"):
        loads_campaign(
            "courses: [straight]\nspeeds_kmh: [20,\n  200]\ntrackers: {stanley: {}}\n",
            file="x.yaml",
        )


# 13 -------------------------------------------------------------------------- missing files
@pytest.mark.parametrize(
    ("course", "want"),
    [
        ("courses/gone.yaml", "c.yaml:5: courses[2]: courses/gone.yaml: file not found"),
        ("gone.csv", "c.yaml:5: courses[2]: gone.csv: file not found"),
        ("{kind: waypoints, file: gone.csv}", "c.yaml:5: courses[2]: gone.csv: file not found"),
    ],
)
def test_missing_course_files_name_the_campaign_and_the_file(tmp_path, course, want):
    camp = tmp_path / "c.yaml"
    camp.write_text(
        f"name: x\ncourses:\n  - straight\n  - circle\n  - {course}\n"
        "speeds_kmh: [20]\ntrackers: {stanley: {}}\n"
    )
    err = one_line_error(pb("validate", str(camp), cwd=tmp_path))
    assert err == f"pathbench: error: {tmp_path}/{want}"


def test_missing_vehicle_file_names_the_campaign_and_the_file(tmp_path):
    camp = tmp_path / "c.yaml"
    camp.write_text("courses: [straight]\nspeeds_kmh: [20]\nvehicle: my.yaml\n"
                    "trackers: {stanley: {}}\n")  # fmt: skip
    err = one_line_error(pb("validate", str(camp), cwd=tmp_path))
    assert err == f"pathbench: error: {camp}:3: vehicle: my.yaml: file not found"


# 14 -------------------------------------------------------------------------- score hints
def test_score_names_every_column_and_suggests_column_mapping(tmp_path):
    f = tmp_path / "psi.csv"
    f.write_text("t,x,y,v,psi\n" + "".join(f"{i},{i},0,1,0\n" for i in range(20)))
    err = one_line_error(pb("score", str(f), "--course", "straight"))
    assert "(found: t, x, y, v, psi;" in err and "(read it with --column yaw=psi)" in err
    pb("score", str(f), "--course", "straight", "--column", "yaw=psi", check=0)
    far = tmp_path / "far.csv"
    far.write_text("t,x,y,yaw\n" + "".join(f"{i},{i},900,0\n" for i in range(20)))
    err = one_line_error(pb("score", str(far), "--course", "lane_change"))
    hint = err.split("the course starts at ")[1]
    assert "e-" not in hint and hint.endswith("m heading 0°)"), hint


# 15 -------------------------------------------------------------------------- report
def test_report_failures_show_gains_and_partial_drives_rank_on_shared_cells(tmp_path):
    from pathbench.report.build import build_report

    camp = loads_campaign(
        "courses: [{kind: straight, name: short, length: 40}]\nspeeds_kmh: [10, 20]\n"
        "sim: {initial_offset: 0.3}\n"
        "trackers:\n  stanley: {k: [1.0, 60.0]}\n  pure_pursuit: {k: [0.3]}\n",
        file="c.yaml",
    )
    res = tmp_path / "r"
    run_campaign(camp, res, executor="serial")
    df = pd.read_parquet(res / "metrics.parquet")
    assert (df["status"] != "ok").any(), "k=60 is meant to diverge"
    # a drive scored on one of the two cells
    drive = tmp_path / "d.parquet"
    pb("simulate", "-c", str(_course_file(tmp_path)), "-v", "20", "-t", "lqr",
       "--sim", "initial_offset=0.3", "--out", str(drive), check=0)  # fmt: skip
    pb("score", str(drive), "--course", str(_course_file(tmp_path)), "--speed-kmh", "20",
       "--results", str(res), "--label", "car", check=0)  # fmt: skip
    rep = build_report(res, fmt="md")
    md = (rep.out / "report.md").read_text()
    fails = md.split("## Runs that did not finish")[1]
    assert "| gains |" in fails.splitlines()[2] and "k=60" in fails
    # the drive started 0.3 m off the path too: it is a recovery run, ranked per cell with
    # the campaign's on the one cell it has, never averaged over cells it lacks
    ranking = md.split("## Ranking, recovery: recovery_distance")[1].split("## Findings")[0]
    table = ranking.split("| course |")[1]
    row10 = next(r for r in table.splitlines() if r.startswith("| short | 10 |"))
    row20 = next(r for r in table.splitlines() if r.startswith("| short | 20 |"))
    assert row10.count("| - |") == 1 and "| - |" not in row20  # car: 20 km/h only
    tally = ranking.split("wins and ties")[1]
    car = next(r for r in tally.splitlines() if r.startswith("| car |"))
    assert car.endswith("| 1 |")  # one cell
    assert rep.missing == 0
    findings = md.split("## Findings")[1]
    assert "short 20 km/h (recovery)" in findings and "short 10 km/h (recovery)" in findings


def _course_file(tmp_path: Path) -> Path:
    f = tmp_path / "short.yaml"
    if not f.exists():
        f.write_text("kind: straight\nname: short\nlength: 40\n")
    return f


# 16 -------------------------------------------------------------------------- tune
def test_tune_by_course_normalises_per_course_and_speed(tmp_path):
    camp = tmp_path / "c.yaml"
    camp.write_text(
        "name: t\ncourses: [{kind: straight, name: short, length: 30}]\n"
        "speeds_kmh: [10, 30]\nsim: {initial_offset: 0.3}\ntrackers: {stanley: {}}\n"
    )
    out = tmp_path / "tune"
    proc = pb("tune", str(camp), "--tracker", "stanley", "--sweep", "k=1,2,4",
              "--sweep", "k_soft=0.5,2", "--by", "course", "--out", str(out), "-j", "1",
              "--refine", check=0)  # fmt: skip
    tbl = pd.read_parquet(out / "tune.parquet")
    assert "speed_kmh" in tbl and set(tbl["speed_kmh"]) == {10.0, 30.0}
    for _, cell in tbl.groupby(["course", "speed_kmh"]):
        assert cell["normalised"].min() == pytest.approx(1.0)  # each cell has its own best
        assert np.allclose(cell["normalised"], cell["objective"] / cell["objective"].min())
    last = proc.stdout.strip().splitlines()[-1]
    assert last.startswith("wrote ") and "heatmap.png" in last and (out / "heatmap.png").is_file()
    # the refinement runs one job at a time, quietly: only the grid's progress is shown
    prog = [ln for ln in proc.stdout.splitlines() if ln.startswith("running:")]
    assert prog and all("/12 jobs" in ln for ln in prog)
    assert "every grid point finished in every cell" in proc.stdout


def test_tune_reports_the_margin_to_the_nearest_failing_grid_point():
    from pathbench.studies.grid import select

    rows = []
    for k in [1.0, 2.0, 3.0, 3.5, 4.0]:
        for v in (10.0, 30.0):
            status = "diverged" if (k >= 3.5 and v == 30.0) else "ok"
            rows.append({"course": "c", "speed_kmh": v, "tracker.k": k, "status": status,
                         "rms_cte": (k - 3.0) ** 2 + (1.0 if v == 10 else 2.0)})  # fmt: skip
    sel = select(pd.DataFrame(rows), ["k"], "rms_cte", ["course"], ["speed_kmh"])
    assert sel.robust == {"k": 3.0}
    nf = sel.nearest_failure
    assert nf["gains"] == {"k": 3.5} and nf["steps"] == 1
    assert nf["failed_in"] == ["course=c, 30 km/h: diverged"]
    assert "k=3.5, 1 grid step away (at course=c, 30 km/h: diverged)" in sel.margin_text()


# 17 -------------------------------------------------------------------------- stale count
def test_force_counts_only_records_actually_left_out(tmp_path):
    res = tmp_path / "r"
    run_campaign(loads_campaign(TINY, file="a.yaml"), res, executor="serial")
    drive = tmp_path / "d.parquet"
    course = tmp_path / "short.yaml"
    course.write_text("kind: straight\nname: short\nlength: 30\n")
    pb("simulate", "-c", str(course), "-v", "20", "-t", "lqr", "--out", str(drive), check=0)
    pb("score", str(drive), "--course", str(course), "--speed-kmh", "20",
       "--results", str(res), check=0)  # fmt: skip
    changed = TINY.replace("k: [1.0, 2.0]", "k: [1.0, 3.0]")
    summary = run_campaign(loads_campaign(changed, file="a.yaml"), res, executor="serial",
                           force=True)  # fmt: skip
    assert summary.stale == 1  # the k=2 job; the external drive is kept, not left out
    assert "external" in set(pd.read_parquet(res / "metrics.parquet")["source"].dropna())


# 18 -------------------------------------------------------------------------- units per tracker
def test_a_gain_shared_by_trackers_shows_each_unit():
    camp = loads_campaign(
        "courses: [straight]\nspeeds_kmh: [20]\n"
        "trackers: {pure_pursuit: {k: [0.2, 0.5]}, stanley: {k: [1, 2]}}\n",
        file="x.yaml",
    )
    assert camp.units["tracker.k"] == "s (pure_pursuit), 1/s (stanley)"
    assert camp.units["tracker.d"] == "m"
    only = loads_campaign(
        "courses: [straight]\nspeeds_kmh: [20]\ntrackers: {stanley: {k: [1, 2]}}\n", file="x"
    )
    assert only.units["tracker.k"] == "1/s"
