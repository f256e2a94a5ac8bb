"""Campaign files: validation with file/line/key, expansion, job identity."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from pathbench.campaign.schema import load_campaign, loads_campaign
from pathbench.cli.app import app
from pathbench.core.errors import ConfigError
from pathbench.core.sweeps import sweep_values

HERE = Path(__file__).parent
BAD = sorted((HERE / "campaigns" / "bad").glob("*.yaml"))
ROOT = HERE.parent


def cli(capsys, *args):
    with pytest.raises(SystemExit) as exc:
        app(args=list(args), prog_name="pathbench")
    out = capsys.readouterr()
    return exc.value.code, out.out, out.err


def test_corpus_is_large_and_varied():
    assert len(BAD) >= 25
    expectations = {f.read_text().splitlines()[0] for f in BAD}
    assert len(expectations) == len(BAD)  # every file a different mistake


@pytest.mark.parametrize("path", BAD, ids=[p.stem for p in BAD])
def test_malformed_campaign_rejected_with_file_line_key(capsys, path):
    expect = path.read_text().splitlines()[0].removeprefix("# expect: ")
    code, _, err = cli(capsys, "validate", str(path))
    assert code == 2
    assert "Traceback" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith(f"pathbench: error: {path}:"), lines[0]
    assert expect in lines[0], lines[0]


def test_malformed_campaign_exit_code_in_a_real_process():
    proc = subprocess.run(
        [sys.executable, "-m", "pathbench", "run", str(BAD[1])],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr and str(BAD[1]) in proc.stderr


def test_paper_expansion_count_and_order():
    camp = load_campaign(ROOT / "campaigns" / "paper.yaml")
    assert len(camp) == expected_jobs(
        yaml.safe_load((ROOT / "campaigns" / "paper.yaml").read_text())
    )
    head = [(j.axes["course"], j.axes["speed_kmh"], j.axes["tracker"]) for j in camp.jobs[:30]]
    trackers = ["pure_pursuit", "stanley", "pid", "lqr", "mpc"]
    assert head == [("straight", 10.0, t) for t in trackers for _ in range(6)]
    # the start (sim variants) is inside the gains: each gain on the path, then 0.5 m off
    assert [j.axes["tracker.k"] for j in camp.jobs[:6]] == [0.2, 0.2, 0.5, 0.5, 1.0, 1.0]
    assert [j.axes["scenario"] for j in camp.jobs[:2]] == ["tracking", "recovery"]
    assert [j.axes["sim.initial_offset"] for j in camp.jobs[:2]] == [0.0, 0.5]
    assert [j.axes["tracker.q1"] for j in camp.jobs[18:24:2]] == [0.3, 1.0, 3.0]
    assert camp.jobs[30].axes["speed_kmh"] == 20.0
    assert camp.jobs[-1].axes["course"] == "sinusoid" and camp.jobs[-1].axes["speed_kmh"] == 35.0
    assert len({j.job_id for j in camp.jobs}) == len(camp)


def test_sweep_forms_and_counts():
    assert sweep_values({"linspace": [1, 2, 3]}, "k") == [1.0, 1.5, 2.0]
    assert sweep_values({"logspace": [0.1, 10, 3]}, "k") == [0.1, 1.0, 10.0]
    assert sweep_values({"range": [0.5, 2.0, 0.5]}, "k") == [0.5, 1.0, 1.5, 2.0]
    assert sweep_values({"range": [1, 10, 3]}, "k") == [1, 4, 7, 10]
    assert sweep_values(3.0, "k") == [3.0]
    camp = loads_campaign("""
courses: [straight, {kind: circle, radius: [15, 25], laps: 0.25}]
speeds_kmh: {range: [10, 30, 10]}
trackers:
  stanley: {k: {linspace: [1, 3, 3]}, k_soft: [0.5, 1.0]}
  pure_pursuit: {}
sim: {initial_offset: [0, 0.5]}
plant: {mass_delta_kg: [0, 180]}
noise: {position_std: 0.01}
seeds: 2
""")
    # 3 courses x 3 speeds x (3*2 + 1) tracker variants x 2 sim x 2 plant x 2 seeds
    assert len(camp) == 3 * 3 * 7 * 2 * 2 * 2
    assert camp.axes["course"] == (
        "straight",
        "circle(radius=15,laps=0.25)",
        "circle(radius=25,laps=0.25)",
    )
    assert camp.axes["plant.mass_delta_kg"] == (0, 180)


def test_duplicates_collapse():
    camp = loads_campaign("""
courses: [straight, straight]
speeds_kmh: [10, 10.0]
trackers: {stanley: {k: [2.5, 2.5]}}
""")
    assert len(camp) == 1 and camp.duplicates == 7


def test_plant_changes_the_plant_not_the_nominal_vehicle():
    camp = loads_campaign("""
courses: [straight]
speeds_kmh: [10]
trackers: {stanley: {}}
vehicle: {name: e2o, mu: 0.8}
plant: {mass_delta_kg: [0, 180]}
""")
    a, b = camp.jobs
    assert a.spec["vehicle"] == b.spec["vehicle"]
    assert a.spec["vehicle"]["mu"] == 0.8 and b.spec["plant"]["mu"] == 0.8
    assert b.spec["plant"]["mass"] == pytest.approx(a.spec["plant"]["mass"] + 180)
    ratio = b.spec["plant"]["mass"] / a.spec["plant"]["mass"]
    assert b.spec["plant"]["iz"] == pytest.approx(a.spec["plant"]["iz"] * ratio)


def test_include_shared_defaults(tmp_path):
    (tmp_path / "base.yaml").write_text(
        "sim: {dt: 0.01, initial_offset: 1.0}\nspeeds_kmh: [10, 20]\ntrackers: {stanley: {}}\n"
    )
    (tmp_path / "c.yaml").write_text(
        "include: base.yaml\nname: inc\nsim: {initial_offset: 0.2}\ncourses: [straight]\n"
    )
    camp = load_campaign(tmp_path / "c.yaml")
    assert len(camp) == 2
    assert camp.jobs[0].spec["sim"]["initial_offset"] == 0.2
    assert camp.jobs[0].spec["sim"]["dt"] == 0.01
    assert camp.resolved["speeds_kmh"] == [10, 20]
    (tmp_path / "d.yaml").write_text("include: base.yaml\ncourses: [straight]\ntrackers: {x: {}}\n")
    with pytest.raises(ConfigError, match=r"d\.yaml:3: trackers\.x: unknown tracker"):
        load_campaign(tmp_path / "d.yaml")


def test_waypoint_course_travels_as_points(tmp_path):
    (tmp_path / "w.csv").write_text("x,y\n0,0\n10,0.5\n20,2\n30,4\n")
    (tmp_path / "c.yaml").write_text(
        "courses: [w.csv]\nspeeds_kmh: [10]\ntrackers: {stanley: {}}\n"
    )
    job = load_campaign(tmp_path / "c.yaml").jobs[0]
    assert job.spec["course"]["params"]["points"][1] == [10.0, 0.5]
    assert job.spec["course"]["params"]["file"] == ""


_ID_SCRIPT = """
from pathbench.campaign.schema import load_campaign
print(",".join(j.job_id for j in load_campaign({path!r}).jobs))
"""


def test_job_ids_are_stable_across_processes():
    path = str(ROOT / "campaigns" / "paper.yaml")
    here = ",".join(j.job_id for j in load_campaign(path).jobs)
    proc = subprocess.run(
        [sys.executable, "-c", _ID_SCRIPT.format(path=path)],
        capture_output=True,
        text=True,
        check=True,
        env={"PYTHONHASHSEED": "7", **__import__("os").environ},
    )
    assert proc.stdout.strip() == here


def test_ids_depend_on_the_spec_and_seeds_on_the_id():
    camp = loads_campaign("courses: [straight]\nspeeds_kmh: [10, 20]\ntrackers: {stanley: {}}\n")
    a, b = camp.jobs
    assert a.job_id != b.job_id and a.rng_seed != b.rng_seed
    again = loads_campaign("courses: [straight]\nspeeds_kmh: [20]\ntrackers: {stanley: {}}\n")
    assert again.jobs[0].job_id == b.job_id and again.jobs[0].rng_seed == b.rng_seed


def test_validate_prints_count_and_axes(capsys):
    code, out, _ = cli(capsys, "validate", str(ROOT / "campaigns" / "paper.yaml"))
    assert code in (0, None)
    assert "speed_kmh" in out and "jobs" in out


def test_smoke_campaign_covers_every_registered_tracker():
    """CI's smoke campaign runs every built-in tracker (the only campaign that must), and
    MPC on both prediction models (the dynamic one as a named variant)."""
    from pathbench.control.trackers import TRACKERS

    camp = load_campaign(ROOT / "campaigns" / "smoke.yaml")
    assert {j.spec["tracker"]["name"] for j in camp.jobs} == set(TRACKERS.names())
    assert set(camp.axes["tracker"]) == set(TRACKERS.names()) | {"mpc_dynamic"}


def expected_jobs(raw: dict) -> int:
    """Jobs of a campaign, counted from its YAML independently of the expansion code:
    courses × speeds × Σ over trackers of the product of their list-valued gains × the
    plant's and sim's list-valued keys × (truth + EKF runs × seeds)."""
    n_gains = 0
    for params in raw["trackers"].values():
        prod = 1
        for v in (params or {}).values():
            prod *= len(v) if isinstance(v, list) else 1
        n_gains += prod
    plant = 1
    for v in [*(raw.get("plant") or {}).values(), *(raw.get("sim") or {}).values()]:
        plant *= len(v) if isinstance(v, list) else 1
    est = raw.get("estimator", "truth")
    est = est if isinstance(est, list) else [est]
    seeds = raw.get("seeds", 1)
    views = ("truth" in est) + ("ekf" in est) * seeds  # truth runs draw nothing: one seed
    return len(raw["courses"]) * len(raw["speeds_kmh"]) * n_gains * plant * views


def test_robustness_campaign_shape():
    """Five trackers under truth and EKF and a stiffness x delay sweep at 20 and 35 km/h."""
    camp = load_campaign(ROOT / "campaigns" / "robustness.yaml")
    assert set(camp.axes["tracker"]) == {"pure_pursuit", "stanley", "pid", "lqr", "mpc"}
    assert camp.axes["speed_kmh"] == (20.0, 35.0)
    assert camp.axes["estimator"] == ("truth", "ekf")
    assert camp.axes["plant.cornering_stiffness_scale"] == (0.7, 1.0, 1.3)
    assert len(camp.axes["plant.extra_steer_delay"]) == 3
    # truth jobs once; EKF jobs for each of the three seeds
    raw = yaml.safe_load((ROOT / "campaigns" / "robustness.yaml").read_text())
    assert len(camp) == expected_jobs(raw)
    truth_jobs = expected_jobs({**raw, "estimator": "truth"})
    assert camp.duplicates == truth_jobs * (raw["seeds"] - 1)  # truth repeats across seeds
    for job in camp.jobs:  # controllers design on the nominal e2o
        assert job.spec["vehicle"]["cf"] == camp.jobs[0].spec["vehicle"]["cf"]


def test_seeds_multiply_only_jobs_that_draw_random_numbers():
    text = """
courses: [straight]
speeds_kmh: [20]
trackers: {stanley: {}}
estimator: [truth, ekf]
road: {bank_deg: [0, 2], gust_std_n: [0, 100]}
seeds: 3
"""
    camp = loads_campaign(text)
    det = [j for j in camp.jobs if j.axes["estimator"] == "truth" and not j.axes["road.gust_std_n"]]
    assert len(det) == 2 and {j.axes["seed"] for j in det} == {0}  # the two bank angles
    rnd = [j for j in camp.jobs if j not in det]
    assert len(rnd) == 6 * 3  # (ekf x 2 banks x 2 gusts + truth x 2 banks x gusts) x 3 seeds
    assert camp.duplicates == 2 * 2
