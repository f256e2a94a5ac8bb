"""Two-stage studies: equal-budget tuning on a training set, held-out evaluation, resume
after a kill, Dask, a plugin tracker tuned with no package change, and the study report."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pandas as pd
import pyarrow.parquet as pq
import pytest
import yaml

from pathbench.campaign.schema import load_campaign
from pathbench.control.trackers import TRACKERS
from pathbench.core.config import Bound, tunable
from pathbench.core.errors import ConfigError
from pathbench.results.records import Record
from pathbench.studies.optimiser import Objective, TuneSettings
from pathbench.studies.study import load_study
from pathbench.studies.study_run import run_study

ROOT = Path(__file__).parent.parent

PLUGIN = '''
import math
from dataclasses import dataclass, field
from pathbench.control.trackers.base import TRACKERS, Tracker

@TRACKERS.register("heading_p")
class HeadingP(Tracker):
    """Steers against the heading and cross-track errors of the CG, with feed-forward."""

    @dataclass(frozen=True)
    class Params:
        k: float = field(default=0.5, metadata={"doc": "cross-track gain", "unit": "rad/m",
                                                "tune": (0.05, 5.0, "log")})

    def steer(self, obs, path):
        ref = self.project(obs.x, obs.y, path)
        e_psi = math.remainder(obs.yaw - ref.heading, 2 * math.pi)
        return -self.params.k * ref.cte - 1.5 * e_psi + math.atan(self.vehicle.wheelbase
                                                                    * ref.curvature)
'''

STUDY = """
name: tiny
vehicle: e2o
plugins: [my_plugin.py]
trackers: {stanley: {}, heading_p: {}}
speed_controller: {pid: {kp: 0.5, ki: 0.1}}
job_timeout_s: 60
study:
  starts:
    on_path: {}
    offset: {initial_offset: 0.4}
  train:
    - courses: [{kind: straight, name: short, length: 40},
                {kind: circle, name: arc, radius: 25, laps: 0.15}]
      speeds_kmh: [20]
  test:
    - courses: [{kind: circle, name: arc_test, radius: 18, laps: 0.15}]
      speeds_kmh: [15, 30]
  tuning: {budget: 10, population: 5, seed: 3, replicates: 1}
  uncertainty:
    - {name: soft, plant: {cornering_stiffness_scale: 0.9}}
"""


@pytest.fixture()
def tiny(tmp_path: Path) -> Path:
    (tmp_path / "my_plugin.py").write_text(PLUGIN)
    f = tmp_path / "tiny.yaml"
    f.write_text(STUDY)
    return f


def test_every_builtin_tracker_declares_bounds_once():
    for name in TRACKERS.names():
        bounds = tunable(TRACKERS.get(name).Params)
        assert bounds, name
        defaults = TRACKERS.get(name).Params()
        for b in bounds:
            # the declared rule: a factor 10 either side of a non-zero default (log scale)
            d = getattr(defaults, b.name)
            if d > 0 and b.scale == "log":
                assert b.low == pytest.approx(d / 10, rel=0.3) and b.high == pytest.approx(
                    d * 10, rel=0.3), (name, b)  # fmt: skip


def test_bound_coordinates_and_flags():
    b = Bound("k", 0.1, 10.0, "log")
    assert b.unit_bounds == (-1.0, 1.0)
    assert b.from_unit(0.0) == 1.0 and b.to_unit(10.0) == 1.0
    assert b.from_unit(0.123456) == float(f"{10**0.123456:.4g}")  # 4 significant digits
    assert b.at_bound(0.101) == "low" and b.at_bound(9.9) == "high" and b.at_bound(1.0) is None
    with pytest.raises(ValueError, match="low > 0"):
        Bound("k", 0.0, 1.0, "log")
    with pytest.raises(ValueError, match="low < high"):
        Bound("k", 2.0, 1.0)


def test_objective_is_the_mean_log_score_per_scenario():
    obj = Objective(comfort_weight=0.5)
    recs = [
        Record("a", "ok", axes={"scenario": "tracking"},
               metrics={"rms_cte": 0.01, "rms_steer_rate": 0.04}),
        Record("b", "ok", axes={"scenario": "tracking"},
               metrics={"rms_cte": 0.0, "rms_steer_rate": 0.0}),  # floors: 1 mm, 1 mrad/s
        Record("c", "ok", axes={"scenario": "recovery"},
               metrics={"rms_cte": 0.2, "rms_steer_rate": 0.1}),
    ]  # fmt: skip
    import math

    track = ((math.log(0.01) + 0.5 * math.log(0.04)) + (math.log(1e-3) + 0.5 * math.log(1e-3))) / 2
    rec = math.log(0.2) + 0.5 * math.log(0.1)
    j, bad = obj.value(recs)
    assert bad == 0 and j == pytest.approx((track + rec) / 2)
    j, bad = obj.value([*recs, Record("d", "diverged")])
    assert j == math.inf and bad == 1
    j, bad = obj.value([*recs, None])  # a run with no record
    assert j == math.inf and bad == 1
    with pytest.raises(Exception, match="unknown metric 'rms_ct'"):
        Objective(accuracy="rms_ct")
    with pytest.raises(Exception, match="budget"):
        TuneSettings(budget=12, population=5)


def _run(study_file: Path, out: Path, **kw):
    return run_study(load_study(study_file), out, **kw)


def test_equal_budget_tuning_is_reproducible_and_resumes(tiny, tmp_path, monkeypatch):
    from pathbench.execution import pool

    started = []
    init = pool.ProcessPool.__init__

    def counted(self, *args, **kwargs):
        started.append(args)
        init(self, *args, **kwargs)

    monkeypatch.setattr(pool.ProcessPool, "__init__", counted)
    a = _run(tiny, tmp_path / "a", workers=2)
    assert len(started) == 1  # one pool for every generation and stage (issue 30)
    monkeypatch.setattr(pool.ProcessPool, "__init__", init)
    # every tracker, the plugin's included, got exactly the budget
    assert {t: len(r.evaluations) for t, r in a.tuned.items()} == {"stanley": 10, "heading_p": 10}
    tune = pq.read_table(tmp_path / "a" / "tune.parquet").to_pandas()
    assert tune.groupby("tracker").size().to_dict() == {"heading_p": 10, "stanley": 10}
    assert pq.read_schema(tmp_path / "a" / "tune.parquet").field("objective").metadata
    summary = json.loads((tmp_path / "a" / "study.json").read_text())
    assert summary["budget"] == 10 and set(summary["tuned"]) == {"stanley", "heading_p"}
    # the best evaluation is the tuned gain, and it is within its declared range
    for t, r in a.tuned.items():
        best = tune[tune["tracker"] == t].sort_values(["objective", "evaluation"]).iloc[0]
        assert json.loads(best["gains"]) == r.best.gains
    assert 0.05 <= a.tuned["heading_p"].best.gains["k"] <= 5.0
    # the same seed gives bit-identical gains, in a fresh folder
    b = _run(tiny, tmp_path / "b", workers=1)
    assert {t: r.best.gains for t, r in a.tuned.items()} == {
        t: r.best.gains for t, r in b.tuned.items()}  # fmt: skip
    assert [e.objective for e in a.tuned["stanley"].evaluations] == [
        e.objective for e in b.tuned["stanley"].evaluations]  # fmt: skip
    # held-out evaluation: tuned gains on train and test, nominal and the variant
    m = pd.read_parquet(tmp_path / "a" / "metrics.parquet")
    assert set(m["split"]) == {"train", "test"} and set(m["variant"]) == {"nominal", "soft"}
    assert set(m["scenario"]) == {"tracking", "recovery"}
    assert len(m) == 2 * 2 * 2 * (2 + 2)  # trackers × variants × starts × (train + test cells)
    st = m[m["tracker"] == "stanley"]
    assert (st["tracker.k"] == a.tuned["stanley"].best.gains["k"]).all()
    # the folder's campaign.yaml is the whole study (issue 28: it held the first block only)
    written = yaml.safe_load((tmp_path / "a" / "campaign.yaml").read_text())
    assert written["study"] == yaml.safe_load(tiny.read_text())["study"]
    # a rerun runs nothing
    before = {p: p.stat().st_mtime_ns for p in (tmp_path / "a").rglob("records/*.parquet")}
    c = _run(tiny, tmp_path / "a", workers=2)
    after = {p: p.stat().st_mtime_ns for p in (tmp_path / "a").rglob("records/*.parquet")}
    assert before == after and before  # no record written again
    assert c.evaluation.ran == 0


def _finished(root):
    """``(folder, job id) → finished time`` of every record under ``root``."""
    from pathbench.results.store import ResultsDir

    out = {}
    for d in {p.parent.parent for p in root.rglob("records/*.parquet")}:
        res = ResultsDir(d)
        for jid in res.finished_ids():
            out[(str(d), jid)] = res.record(jid).finished
    return out


def test_tuning_killed_with_sigkill_resumes_without_rerunning(tiny, tmp_path):
    out = tmp_path / "k"
    cmd = [sys.executable, "-m", "pathbench", "study", str(tiny), "--out", str(out), "-j", "1",
           "--quiet"]  # fmt: skip
    env = {**os.environ, "PATHBENCH_RECORDS_FLUSH_S": "0.1"}  # parts often, to kill between
    proc = subprocess.Popen(cmd, cwd=tmp_path, start_new_session=True, env=env)
    deadline = time.time() + 60
    while time.time() < deadline and len(_finished(out)) < 12:
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    done = _finished(out)
    assert len(done) >= 12
    assert not (out / "study.json").exists()  # it was killed mid-tuning
    res = _run(tiny, out, workers=2)
    after = _finished(out)
    for key, when in done.items():
        assert after[key] == when, f"{key} ran again"
    ref = _run(tiny, tmp_path / "ref", workers=2)
    assert {t: r.best.gains for t, r in res.tuned.items()} == {
        t: r.best.gains for t, r in ref.tuned.items()}  # fmt: skip


def test_study_on_dask_gives_the_same_gains(tiny, tmp_path):
    proc = _run(tiny, tmp_path / "p", workers=2)
    dask = _run(tiny, tmp_path / "d", executor="dask", workers=2)
    assert {t: r.best.gains for t, r in dask.tuned.items()} == {
        t: r.best.gains for t, r in proc.tuned.items()}  # fmt: skip


def test_study_report_ranks_scenarios_apart_with_ties_and_claims(tiny, tmp_path):
    from pathbench.report.build import build_report

    _run(tiny, tmp_path / "r", workers=2)
    claims = tmp_path / "claims.yaml"
    claims.write_text("""
claims:
  - id: stanley_best
    quote: "Stanley is best on the tracking runs"
    where: {scenario: tracking}
    best_in: {tracker: stanley, metric: rms_cte, per: [course, speed_kmh]}
""")
    rep = build_report(tmp_path / "r", fmt="md", claims=[claims])
    md = (rep.out / "report.md").read_text()
    assert "## Equal-budget tuning" in md and "budget of **10 closed-loop evaluations" in md
    assert "## Ranking, tracking, train set: rms_cte" in md
    assert "## Ranking, recovery, test set: recovery_distance" in md
    assert "Train against test" in md
    assert "Stanley is best on the tracking runs" in md
    assert (rep.out / "tuning_history.png").is_file()
    assert (rep.out / "claims.md").read_text().count("\n") == 3  # header, rule, one claim
    # the README's findings block is cut from such reports
    from pathbench.report.readme import END, START, findings_block, splice

    block = findings_block(rep.out, rep.out)
    assert block.startswith(START) and block.endswith(END)
    assert "#### Tuned gains (equal budgets)" in block and "| heading_p | 10 |" in block
    assert "Stanley is best on the tracking runs" in block
    assert splice(f"a\n{START}\nold\n{END}\nb", block) == f"a\n{block}\nb"


@pytest.mark.parametrize(
    ("old", "new", "message", "line"),
    [
        ("  tuning: {", "  colour: red\n  tuning: {", "study.colour: unknown key", 19),
        ("      speeds_kmh: [20]", "      speeds_kmh: [20]\n      starts: [of]",
         "study.train[0].starts: unknown start 'of'", 16),
        ("budget: 10,", "budget: 12,", "study.tuning.budget", 19),
        ("replicates: 1}", "replicates: 1, objective: {comfort: jerk}}",
         "study.tuning.objective.comfort", 19),
        ("    offset: {initial_offset: 0.4}", "    offset: {initial_ofset: 0.4}",
         "study.starts.offset.initial_ofset: unknown start setting", 11),
    ],
)  # fmt: skip
def test_study_mistakes_are_located(tmp_path, old, new, message, line):
    (tmp_path / "my_plugin.py").write_text(PLUGIN)
    assert old in STUDY
    f = tmp_path / "s.yaml"
    f.write_text(STUDY.replace(old, new))
    with pytest.raises(ConfigError) as exc:
        load_study(f)
    assert message in str(exc.value)
    assert exc.value.file == str(f) and exc.value.line == line, str(exc.value)


def test_compare_study_and_claims_files_load():
    from pathbench.studies.claims import load_claims

    st = load_study(ROOT / "campaigns" / "compare.yaml")
    # every registered tracker, and MPC on both prediction models
    train = st.campaign(st.train)
    assert set(st.trackers) == set(TRACKERS.names()) | {"mpc_dynamic"}
    models = {j.axes["tracker"]: j.spec["tracker"]["params"].get("model") for j in train.jobs}
    assert models["mpc"] == "kinematic" and models["mpc_dynamic"] == "dynamic"
    assert {j.spec["tracker"]["name"] for j in train.jobs} == set(TRACKERS.names())
    train, test = st.campaign(st.train), st.campaign(st.test)
    assert {j.axes["course"] for j in train.jobs} == {"straight", "lane_change", "circle",
                                                      "sinusoid"}  # fmt: skip
    assert not {j.axes["course"] for j in train.jobs} & {j.axes["course"] for j in test.jobs}
    assert max(j.axes["speed_kmh"] for j in test.jobs) >= 45
    assert {j.axes["scenario"] for j in test.jobs} == {"tracking", "recovery"}
    claims = load_claims(ROOT / "campaigns" / "claims" / "paper.yaml")
    assert len(claims) >= 20
    assert load_campaign(ROOT / "campaigns" / "paper.yaml").axes["scenario"] == (
        "tracking", "recovery")  # fmt: skip


def test_a_study_file_given_to_run_says_how_to_run_it():
    with pytest.raises(ConfigError, match=r"study: this is a study file .* `pathbench study FILE`"):
        load_campaign(ROOT / "campaigns" / "compare.yaml")


def test_tune_with_a_budget_uses_the_declared_ranges(tmp_path):
    """``pathbench tune --budget``: the study's optimiser on one campaign, no grid."""
    camp = tmp_path / "c.yaml"
    camp.write_text("courses: [{kind: straight, name: s, length: 30}]\nspeeds_kmh: [20]\n"
                    "sim: {initial_offset: 0.3}\ntrackers: {stanley: {}}\n")  # fmt: skip
    out = tmp_path / "t"
    res = subprocess.run([sys.executable, "-m", "pathbench", "tune", str(camp), "-t", "stanley",
                          "--budget", "10", "--out", str(out), "-j", "2"], capture_output=True,
                         text=True)  # fmt: skip
    assert res.returncode == 0, res.stderr
    tune = pq.read_table(out / "tune.parquet").to_pandas()
    assert len(tune) == 10 and set(tune["tracker"]) == {"stanley"}
    k = tune["tracker.k"]
    assert (k >= 0.25).all() and (k <= 25).all()  # Stanley's declared range
    best = tune.sort_values(["objective", "evaluation"]).iloc[0]
    assert f"stanley: {{k: {best['tracker.k']:g}" in res.stdout
    bad = subprocess.run([sys.executable, "-m", "pathbench", "tune", str(camp), "-t", "stanley",
                          "--budget", "12"], capture_output=True, text=True,
                         cwd=tmp_path)  # fmt: skip
    assert bad.returncode == 2 and "budget: must be a whole number of generations" in bad.stderr


def test_tracking_runs_show_the_spread_the_start_offset_hides(e2o):
    """Lane change at 35 km/h, default gains: started on the path, the best and the worst
    tracker differ by more than 5x in RMS cte; started 0.5 m off it, the recovery sets the
    score and the spread shrinks below 2x (the issue's measurement, kept as a check)."""
    import pathbench as pb

    def rms(trk: str, offset: float) -> float:
        spec = pb.RunSpec.create(course="lane_change", speed_kmh=35, tracker=trk, vehicle=e2o,
                                 speed_controller="pid", speed_params={"kp": 0.5, "ki": 0.1},
                                 sim={"initial_offset": offset})  # fmt: skip
        res = pb.simulate(spec)
        assert res.status == "ok"
        return res.metrics["rms_cte"]

    names = ["pure_pursuit", "stanley", "pid", "lqr", "mpc"]
    on = {t: rms(t, 0.0) for t in names}
    off = {t: rms(t, 0.5) for t in names}
    assert max(on.values()) / min(on.values()) > 5.0, on
    assert max(off.values()) / min(off.values()) < 2.0, off


def test_validate_shows_a_studys_stages_without_running(tiny, tmp_path):
    res = subprocess.run([sys.executable, "-m", "pathbench", "validate", str(tiny)],
                         capture_output=True, text=True, cwd=tmp_path)  # fmt: skip
    assert res.returncode == 0, res.stderr
    assert "study tiny: 2 trackers, 10 evaluations each" in res.stdout
    # 2 training cells × 2 starts = 4 runs per evaluation; 4 × 10 tuning runs per tracker
    import re

    assert "then 32 evaluation runs" in res.stdout
    row = r"heading_p\s*│\s*k 0\.05–5 rad/m\s*│\s*4\s*│\s*40\s*│"
    assert re.search(row, res.stdout), res.stdout
    assert not (tmp_path / "results").exists()


def test_a_named_variant_is_tuned_and_reported_as_its_own_tracker(tmp_path):
    """``mpc_dynamic: {tracker: mpc, model: dynamic}``: its jobs run the registered tracker
    with the fixed parameter, carry the label in the ``tracker`` column, and are tuned apart
    from the plain entry (each on its own jobs only)."""
    from pathbench.campaign.schema import contestant, loads_campaign
    from pathbench.studies.optimiser import with_params

    camp = loads_campaign(
        textwrap.dedent("""
        name: variants
        courses: [straight]
        speeds_kmh: [20]
        trackers:
          mpc: {}
          mpc_dynamic: {tracker: mpc, model: dynamic}
    """)
    )
    by = {contestant(j): j for j in camp.jobs}
    assert set(by) == {"mpc", "mpc_dynamic"}
    assert by["mpc_dynamic"].spec["tracker"]["name"] == "mpc"
    assert by["mpc_dynamic"].spec["tracker"]["params"]["model"] == "dynamic"
    assert by["mpc_dynamic"].job_id != by["mpc"].job_id
    tuned = with_params([by["mpc_dynamic"]], "mpc_dynamic", {"w_cte": 30.0})[0]
    assert tuned.spec["tracker"] == {**tuned.spec["tracker"], "name": "mpc"}
    assert tuned.spec["tracker"]["params"]["model"] == "dynamic"
    assert tuned.spec["tracker"]["params"]["w_cte"] == 30.0
    assert contestant(tuned) == "mpc_dynamic"
    # a campaign of the variant alone (its units are its own), and the tuned snippet keeps
    # the variant's entries so that it can be pasted back
    from pathbench.campaign.schema import variant_fixed
    from pathbench.studies.grid import Selection

    alone = loads_campaign(
        "name: x\ncourses: [straight]\nspeeds_kmh: [20]\n"
        "trackers:\n  mpc_dynamic: {tracker: mpc, model: dynamic}\n"
    )
    assert alone.units["tracker.w_cte"] == "1/m^2"
    fixed = variant_fixed(alone, "mpc_dynamic")
    assert fixed == {"tracker": "mpc", "model": "dynamic"} and variant_fixed(alone, "mpc") == {}
    sel = Selection(pd.DataFrame(), pd.DataFrame(), {"w_cte": 30.0}, 1.0, ["w_cte"])
    assert sel.snippet("mpc_dynamic", fixed) == (
        "trackers:\n  mpc_dynamic: {tracker: mpc, model: dynamic, w_cte: 30}"
    )
    with pytest.raises(ConfigError, match="is a registered tracker: a variant needs its own"):
        loads_campaign("name: x\ncourses: [straight]\nspeeds_kmh: [20]\n"
                       "trackers:\n  stanley: {tracker: mpc}\n")  # fmt: skip


def test_the_comparisons_recovery_cells_are_distinct_measurements():
    """Issue 29: u_turn and loop share their opening straight, so 23 of 28 recovery distances
    were identical — two measurements counted twice. No two held-out recovery cells at one
    speed may share the geometry of their first 25 m (a recovery from 0.5 m at 15–30 km/h
    was over within 15 m in make run's study), and some recovery starts on a curve."""
    import numpy as np

    study = load_study(ROOT / "campaigns" / "compare.yaml")
    camp = study.campaign(study.test)
    cells: dict[tuple[str, float], object] = {}
    for j in camp.jobs:
        if j.axes["scenario"] == "recovery":
            cells.setdefault((j.axes["course"], j.axes["speed_kmh"]), j.run_spec().course.path)
    assert len(cells) >= 6
    s = np.linspace(0.0, 25.0, 101)
    opening = {k: np.array([p.evaluate(float(x))[3] for x in s]) for k, p in cells.items()}
    keys = sorted(opening)
    for i, a in enumerate(keys):
        for b in keys[i + 1 :]:
            if a[1] == b[1]:
                assert not np.allclose(opening[a], opening[b], atol=1e-9), (a, b)
    on_curve = [k for k, k_s in opening.items() if abs(k_s[0]) > 1e-3]
    assert on_curve, "no recovery starts on a curve"


def test_replicated_tuning_and_the_conditions_of_the_held_out_test(tiny, tmp_path):
    """Issue 29, items 1, 4, 5, 7: each tracker tuned with R seeds (the tuned gains the lowest
    J, each replicate reproducible on its own), the held-out test with every replicate's
    gains and under each condition in folders of their own, and the report's robustness and
    transfer tables."""
    from pathbench.report.build import build_report

    text = tiny.read_text().replace("seed: 3, replicates: 1}", "seed: 3, replicates: 2}")
    text += (
        "  conditions:\n"
        '    - {name: "EKF, no GNSS", estimator: ekf, seeds: 2}\n'
        '    - {name: "CommonRoad ST", sim: {model: commonroad_st}}\n'
    )
    f = tmp_path / "rep.yaml"
    f.write_text(text)
    st = load_study(f)
    assert [(c.name, c.kind, c.slug) for c in st.conditions] == [
        ("EKF, no GNSS", "localisation", "ekf-no-gnss"),
        ("CommonRoad ST", "plant model", "commonroad-st")]  # fmt: skip
    out = tmp_path / "rep"
    res = _run(f, out, workers=2)
    tune = pq.read_table(out / "tune.parquet").to_pandas()
    assert tune.groupby(["tracker", "seed"]).size().to_dict() == {
        (t, s): 10 for t in ("heading_p", "stanley") for s in (3, 4)}  # fmt: skip
    for t, reps in res.replicates.items():
        assert [r.seed for r in reps] == [3, 4]
        assert res.tuned[t] is min(reps, key=lambda r: (r.best.objective, r.seed))
    # replicate seed 4 alone gives the same gains as in the replicated study
    alone = tmp_path / "alone.yaml"
    alone.write_text(STUDY.replace("seed: 3, replicates: 1}", "seed: 4, replicates: 1}"))
    single = _run(alone, tmp_path / "alone", workers=2)
    assert {t: r.best.gains for t, r in single.tuned.items()} == {
        t: reps[1].best.gains for t, reps in res.replicates.items()}  # fmt: skip
    # every replicate's gains on the held-out cells, nominal plant
    reps = pd.read_parquet(out / "replicates" / "metrics.parquet")
    assert set(reps["split"]) == {"test"} and set(reps["variant"]) == {"nominal"}
    for t, rs in res.replicates.items():
        for r in rs:
            k = next(iter(r.best.gains))
            assert (reps.loc[reps["tracker"] == t, f"tracker.{k}"] == r.best.gains[k]).sum() == 4
    ekf = pd.read_parquet(out / "conditions" / "ekf-no-gnss" / "metrics.parquet")
    assert len(ekf) == 2 * 4 * 2 and set(ekf["seed"]) == {0, 1}  # trackers × cells × seeds
    assert set(ekf["estimator"]) == {"ekf"} and set(ekf["condition"]) == {"EKF, no GNSS"}
    cr = pd.read_parquet(out / "conditions" / "commonroad-st" / "metrics.parquet")
    assert set(cr["sim.model"]) == {"commonroad_st"} and len(cr) == 8
    summary = json.loads((out / "study.json").read_text())
    assert [c["folder"] for c in summary["conditions"]] == [
        "conditions/ekf-no-gnss", "conditions/commonroad-st"]  # fmt: skip
    assert [r["seed"] for r in summary["replicates"]["stanley"]] == [3, 4]
    build_report(out)
    md = (out / "report" / "report.md").read_text()
    head = ("| cell | nominal | perturbed cars | replicates (2) | CommonRoad ST | true state: all "
            "axes | EKF, no GNSS | overall |")  # fmt: skip
    assert head in md
    assert "### runs lost per axis (tracking, test set)" in md
    assert "### transfer to CommonRoad ST (tracking, test set)" in md
    assert "### wins and ties per axis (recovery, test set)" in md
    # the README's headline is cut from such a report: per axis, tracking and recovery
    from pathbench.report.readme import HEAD_END, HEAD_START, headline_block

    block = headline_block({"compare": out / "report"})  # the second car's report is optional
    assert block.startswith(HEAD_START) and block.endswith(HEAD_END)
    assert block.count("| tracker (wins / ties) | nominal | perturbed cars | replicates (2) |") == 2
    # a rerun runs nothing in any stage (tuning replicates, evaluation, replicates, conditions)
    parts = {p: p.stat().st_mtime_ns for p in out.rglob("records/*.parquet")}
    _run(f, out, workers=2)
    assert {p: p.stat().st_mtime_ns for p in out.rglob("records/*.parquet")} == parts
    assert any("conditions" in p.parts for p in parts) and any(
        "replicates" in p.parts for p in parts
    )


@pytest.mark.parametrize(("old", "new", "key"), [
    ("estimator: ekf, seeds: 2}", "estimator: ekff, seeds: 2}", "study.conditions[0].estimator"),
    ("cornering_stiffness_scale: 0.9", "cornering_stiffnes_scale: 0.9",
     "study.uncertainty[0].plant.cornering_stiffnes_scale"),
])  # fmt: skip
def test_a_mistake_in_a_condition_or_a_variant_names_its_entry(tmp_path, old, new, key):
    """A new user's finding: the key of such a mistake lost its study entry."""
    text = (ROOT / "campaigns" / "compare_smoke.yaml").read_text().replace(old, new)
    f = tmp_path / "s.yaml"
    f.write_text(text.replace("claims: claims/paper.yaml\n", ""))
    with pytest.raises(ConfigError) as err:
        load_study(f)
    line = next(i for i, ln in enumerate(text.replace("claims: claims/paper.yaml\n", "")
                                         .splitlines(), 1) if new in ln)  # fmt: skip
    assert err.value.key == key and err.value.line == line, str(err.value)
