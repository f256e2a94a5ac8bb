"""The curvature-limited speed profile: closed forms, the closed loop, bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest

import pathbench as pb
from pathbench.campaign.schema import loads_campaign
from pathbench.control.speed.profiles import Curvature, make_profile
from pathbench.core.errors import ConfigError
from pathbench.model.courses import build_course
from pathbench.model.path import Path
from pathbench.sim.loop import simulate
from pathbench.sim.runspec import RunSpec

P = Curvature.Params(a_lat_max=3.0, a_accel_max=1.5, a_brake_max=3.0, ds=0.5)


def test_on_a_circle_the_profile_is_the_lateral_limit_or_the_cap():
    circle = Path.from_segments([("arc", 300.0, 1 / 20)])
    _, v = Curvature.speeds(50 / 3.6, P, circle)
    assert v == pytest.approx(math.sqrt(3.0 * 20), rel=1e-12)  # √(a_lat R) = 7.75 m/s
    _, v = Curvature.speeds(20 / 3.6, P, circle)  # the cap is lower: the cap
    assert v == pytest.approx(20 / 3.6, rel=1e-12)


def test_braking_and_acceleration_segments_have_the_closed_form_lengths():
    """Straight 200 m, arc of 30 m radius for 60 m, straight 200 m, cap 60 km/h: braking
    starts (v1² − v2²)/(2 a_brake) before the arc, acceleration ends (v1² − v2²)/(2 a_accel)
    after it (to two grid steps: the step in which the speed crosses, and the step in which
    the curvature's sampling puts the end of the arc), and the arc is driven at √(a_lat R)."""
    path = Path.from_segments([("line", 200.0), ("arc", 60.0, 1 / 30), ("line", 200.0)])
    v1, v2 = 60 / 3.6, math.sqrt(3.0 * 30)
    fine = Curvature.Params(a_lat_max=3.0, a_accel_max=1.5, a_brake_max=3.0, ds=0.1)
    s, v = Curvature.speeds(v1, fine, path)
    below = s[v < v1 - 1e-9]
    brake_from = 200 - (v1**2 - v2**2) / (2 * 3.0)  # 31.3 m before the arc
    accel_to = 260 + (v1**2 - v2**2) / (2 * 1.5)  # 62.6 m after it
    assert below[0] == pytest.approx(brake_from, abs=2 * fine.ds)
    assert below[-1] == pytest.approx(accel_to, abs=2 * fine.ds)
    on_arc = (s > 200.5) & (s < 259.5)
    assert v[on_arc] == pytest.approx(v2, rel=1e-9)
    f = make_profile("curvature", {}, v1, path)
    assert f(0.0) == pytest.approx(v1) and f(230.0) == pytest.approx(v2)
    assert f(1e6) == pytest.approx(v1)  # past the end: the last value


def test_a_u_turn_at_50_kmh_is_driven_with_the_profile_and_not_without():
    """At a constant 50 km/h Stanley leaves the U-turn; with the curvature profile (cap
    50 km/h) it completes it close to the path, in about the profile's own time."""
    veh = pb.load_vehicle("e2o")
    course = build_course("u_turn", {})
    const = simulate(RunSpec.create(course=course, speed_kmh=50, tracker="stanley", vehicle=veh))
    assert const.status == "diverged" and math.isnan(const.metrics["course_time"])
    spec = RunSpec.create(course=course, speed_kmh=50, tracker="stanley", vehicle=veh,
                          profile=("curvature", {}))  # fmt: skip
    res = simulate(spec)
    m = res.metrics
    assert res.status == "ok" and m["completion"] == 1.0 and m["max_abs_cte"] < 0.2
    assert m["course_time"] == pytest.approx(spec.reference().duration, rel=0.05)
    dist = float(np.asarray(res.trace["dist"])[-1])
    assert m["mean_speed"] == pytest.approx(dist / m["course_time"], rel=1e-9)


def _campaign(profile: str, speed: float = 30) -> str:
    return (f"name: c\ncourses: [u_turn]\nspeeds_kmh: [{speed}]\ntrackers: {{stanley: {{}}}}\n"
            f"speed_profile: {profile}\n")  # fmt: skip


@pytest.mark.parametrize("bad", ["{curvature: {a_lat_max: 0}}", "{curvature: {a_brake_max: -1}}",
                                 "{curvature: {ds: 0}}"])  # fmt: skip
def test_limits_that_are_not_positive_are_refused(bad):
    with pytest.raises(ConfigError, match="must be > 0"):
        loads_campaign(_campaign(bad))


def test_a_cap_above_the_top_speed_is_refused():
    with pytest.raises(ConfigError, match="speed"):
        loads_campaign(_campaign("{curvature: {}}", speed=400))
    assert len(loads_campaign(_campaign("{curvature: {}}"))) == 1


def test_the_generated_track_files_are_what_their_generator_writes():
    import sys
    from pathlib import Path as FsPath

    root = FsPath(__file__).resolve().parent.parent
    sys.path.insert(0, str(root / "tools"))
    try:
        import make_road_course
    finally:
        sys.path.pop(0)
    for name, make in make_road_course.FILES.items():
        assert (root / "courses" / name).read_text() == make_road_course.text(make()), name


@pytest.mark.slow
def test_the_long_drive_campaign_finishes_every_tracker_at_the_30_kmh_cap(tmp_path):
    """campaigns/long_drive.yaml at its 30 km/h cap: ten laps of the loop, the 3 km road and
    three laps of the circuit, every tracker at its default gains finishes (the higher caps
    may lose runs: a result); on the two track files the lane is the track's own edges."""
    from pathlib import Path as FsPath

    import pandas as pd

    from pathbench.campaign.schema import load_campaign
    from pathbench.execution.runner import run_campaign

    camp = load_campaign(FsPath(__file__).resolve().parent.parent / "campaigns/long_drive.yaml")
    run_campaign(camp, tmp_path, only={"speed_kmh": ["30"]}, workers=2)
    df = pd.read_parquet(tmp_path / "metrics.parquet")
    assert len(df) == 18 and (df["status"] == "ok").all(), df[["tracker", "course", "reason"]]
    assert (df["completion"] == 1.0).all() and df["course_time"].notna().all()
    assert (df["mean_speed"] * 3.6 <= 30.0 + 0.5).all()
    tracks = df[df["course"].isin(["road_3km", "circuit"])]
    assert len(tracks) == 12 and (tracks["time_beyond_lane"] == 0.0).all()
    # the margin is to the real edges (half-widths 1.5-2 m and 5-6 m), not to the 0.5 m band
    assert (tracks["min_margin_to_edge"] > 0.5).all()
    assert (tracks["min_margin_to_edge"] - (1.5 - tracks["max_abs_cte"]) > -1e-9).all()
