"""RunSpec: one description of a run, the same from a campaign and from hand."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import pathbench as pb
from pathbench.campaign.job import execute
from pathbench.campaign.schema import load_campaign, loads_campaign
from pathbench.core.errors import ConfigError
from pathbench.sim.runspec import RunSpec

ROOT = Path(__file__).parent.parent


CAMPAIGNS = [f for f in sorted((ROOT / "campaigns").glob("*.yaml"))
             if "study:" not in f.read_text()]  # fmt: skip


@pytest.mark.parametrize("campaign", CAMPAIGNS, ids=str)
def test_a_jobs_spec_survives_the_round_trip(campaign):
    jobs = list(load_campaign(campaign).jobs)
    for job in jobs[:: max(1, len(jobs) // 60)]:
        spec = RunSpec.from_job(job.spec)
        assert spec.to_job_spec() == job.spec
        assert spec.job_id == job.job_id and spec.rng_seed == job.rng_seed


def test_a_run_by_hand_is_the_campaign_job():
    camp = loads_campaign(
        "courses: [lane_change]\nspeeds_kmh: [20]\ntrackers: {stanley: {k: 2}}\n"
        "estimator: ekf\nsensors: {gnss_hz: 1}\nroad: {gust_std_n: 100}\nseeds: [3]\n"
        "sim: {initial_offset: 0.3}\n",
        file="x.yaml",
    )
    (job,) = list(camp.jobs)
    spec = RunSpec.create(
        course="lane_change", speed_kmh=20, tracker="stanley", tracker_params={"k": 2},
        sim={"initial_offset": 0.3}, estimator="ekf", sensors={"gnss_hz": 1},
        road={"gust_std_n": 100}, seed=3,
    )  # fmt: skip
    assert spec.job_id == job.job_id
    by_hand = pb.simulate(spec)
    from_campaign = execute(job)
    assert by_hand.status == from_campaign.status == "ok"
    assert by_hand.metrics["rms_cte"] == pytest.approx(from_campaign.metrics["rms_cte"])
    np.testing.assert_allclose(by_hand.trace["cte"], from_campaign.trace["cte"], atol=1e-6)


@pytest.mark.parametrize(
    ("kwargs", "key", "needle"),
    [
        ({"estimator": "ekf", "noise": {"position_std": 0.1}}, "noise", "exclude each other"),
        ({"sensors": {"gnss_hz": 1}}, "sensors", "read only by the EKF"),
        ({"estimator": "ekf", "sensors": {"gnss_hz": 3}}, "sensors.gnss_hz", "whole multiple"),
        ({"speed_kmh": 500}, "speed_kmh", "above the top speed"),
        ({"estimator": "ekff"}, "estimator", "(known: truth, ekf) (did you mean 'ekf'?)"),
        ({"estimator": "kalman"}, "estimator", "unknown estimator 'kalman' (known: truth, ekf)"),
        ({"tracker_params": {"kk": 1}}, "trackers.stanley.kk", "did you mean 'k'?"),
        ({"sim": {"control_hz": 33}}, "sim.control_hz", "whole multiple"),
    ],
)
def test_rules_between_the_parts_are_checked_once_at_construction(kwargs, key, needle):
    args = {"course": "straight", "speed_kmh": 20, "tracker": "stanley", **kwargs}
    with pytest.raises(ConfigError) as exc:
        RunSpec.create(**args)
    assert exc.value.key == key and needle in str(exc.value)


def test_the_plant_differs_from_the_design_vehicle():
    e2o = pb.load_vehicle("e2o")
    heavy = e2o.replace(mass=1085.0)
    spec = RunSpec.create(course="straight", speed_kmh=20, tracker="lqr", plant=heavy)
    tracker, _ = spec.controllers()
    assert spec.car is heavy and tracker.vehicle == e2o
    assert spec.to_job_spec()["plant"]["mass"] == 1085.0


def test_one_rule_says_whether_a_run_draws_random_numbers():
    """Regression (issue 28): the campaign's seed rule and the simulator's were two functions
    that disagreed on bank and wind (deterministic, yet 'drawn' for the simulator). Now both
    ask RunSpec.draws_random_numbers: a banked, windy run is one job whatever its seed; a
    gusty one draws, and its seed matters."""
    from pathbench.sim.loop import simulate

    banked = {"bank": 0.035, "wind_force_n": 300}
    calm = [RunSpec.create(course="straight", speed_kmh=20, tracker="stanley", road=banked,
                           seed=s) for s in (0, 3)]  # fmt: skip
    assert not calm[0].draws_random_numbers and calm[0].job_id == calm[1].job_id
    gusty = [RunSpec.create(course="straight", speed_kmh=20, tracker="stanley",
                            road={"gust_std_n": 200}, seed=s) for s in (0, 3)]  # fmt: skip
    assert all(g.draws_random_numbers for g in gusty) and gusty[0].job_id != gusty[1].job_id
    a, b = (simulate(g).metrics["rms_cte"] for g in gusty)
    assert a != b
    src = (Path(__file__).parent.parent / "pathbench/sim/loop.py").read_text()
    assert "drawn = spec.draws_random_numbers" in src and "or spec.sensors is not None" not in src


# ------------------------------------------------------------------ property: one canonical form
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

_GAINS = {"stanley": ("k", 0.5, 5.0), "pure_pursuit": ("k", 0.1, 1.0), "pid": ("kp", 0.05, 1.0),
          "lqr": ("r", 0.5, 50.0), "rear_wheel_feedback": ("k_e", 0.1, 2.0)}  # fmt: skip


@st.composite
def _campaigns(draw) -> str:
    """A campaign that touches every section with a random subset of its options."""
    courses = draw(st.lists(st.sampled_from(["straight", "circle", "lane_change", "sinusoid",
                                             "{kind: circle, radius: 25}"]),
                            min_size=1, max_size=2, unique=True))  # fmt: skip
    speeds = draw(st.lists(st.sampled_from([10, 20, 35]), min_size=1, max_size=2, unique=True))
    names = draw(st.lists(st.sampled_from(sorted(_GAINS)), min_size=1, max_size=2, unique=True))
    trackers = []
    for n in names:
        gain, lo, hi = _GAINS[n]
        vals = draw(st.lists(st.floats(lo, hi).map(lambda v: round(v, 3)), min_size=1,
                             max_size=2, unique=True))  # fmt: skip
        trackers.append(f"{n}: {{{gain}: {vals}}}")
    lines = [f"courses: [{', '.join(courses)}]", f"speeds_kmh: {speeds}",
             f"trackers: {{{', '.join(trackers)}}}"]  # fmt: skip
    if draw(st.booleans()):
        lines.append(f"sim: {{initial_offset: {draw(st.sampled_from([0, 0.5, [0, 0.3]]))}, "
                     f"initial_heading_deg: {draw(st.sampled_from([0, 5]))}}}")  # fmt: skip
    estimator = draw(st.sampled_from(["truth", "ekf", "[truth, ekf]", "noise"]))
    if estimator == "noise":
        lines.append(f"noise: {{position_std: {draw(st.sampled_from([0.0, 0.05]))}}}")
    elif estimator != "truth":
        lines += [f"estimator: {estimator}",
                  f"sensors: {{gnss_hz: {draw(st.sampled_from([0, 1, [0, 10]]))}}}"]  # fmt: skip
    road = draw(st.sampled_from(["", "{bank_deg: 2}", "{gust_std_n: 100}", "{grade_pct: 3}"]))
    if road:
        lines.append(f"road: {road}")
    plant = draw(st.sampled_from(["", "{mass_delta_kg: 180}", "{mu: [1.0, 0.8]}"]))
    if plant:
        lines.append(f"plant: {plant}")
    if draw(st.booleans()):
        lines.append("speed_controller: {adaptive_pid: {}}")
    lines.append(f"seeds: {draw(st.sampled_from([1, 2, '[4, 7]']))}")
    return "\n".join(lines) + "\n"


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(_campaigns())
def test_every_job_is_its_runs_canonical_form(text):
    """Issue 28: a campaign's job spec is what RunSpec.to_job_spec writes for its run (the
    one serializer), so the round trip is the identity and the id is the run's id; seeds
    multiply exactly the runs that draw random numbers."""
    camp = loads_campaign(text, file="gen.yaml")
    for job in camp.jobs:
        run = RunSpec.from_job(job.spec)
        assert run.to_job_spec() == job.spec
        assert run.job_id == job.job_id and run.rng_seed == job.rng_seed
        assert job.axes["seed"] == job.spec["seed"]
        if not run.draws_random_numbers:
            assert job.spec["seed"] == 0
    assert len(set(camp.jobs.ids)) == len(camp.jobs)
