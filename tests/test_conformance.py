"""Every registered tracker on every course at 10 km/h finishes with status ok (the long
drives, a kilometre or more, are run at 30 km/h by the long-drive campaign's test)."""

from __future__ import annotations

import math

import pytest

import pathbench as pb
from pathbench.control.speed import SPEED_CONTROLLERS
from pathbench.control.trackers import TRACKERS
from pathbench.model.courses import course_names


@pytest.mark.parametrize("vehicle", pb.VEHICLES.names())
@pytest.mark.parametrize("tracker", TRACKERS.names())
@pytest.mark.slow
def test_every_tracker_every_course(vehicle, tracker):
    veh = pb.load_vehicle(vehicle)
    for course in course_names():
        if pb.load_course(course).length >= 1000.0:
            continue
        for speed in SPEED_CONTROLLERS.names():
            trk = TRACKERS.get(tracker)({}, veh)
            spd = SPEED_CONTROLLERS.get(speed)({}, veh)
            res = pb.closed_loop(pb.load_course(course), veh, trk, spd, 10 / 3.6)
            assert res.status == "ok", (course, speed, res.reason)
            core = ("rms_cte", "max_abs_cte", "rms_heading_err", "rms_steer_rate",
                    "max_lat_accel", "rms_speed_error", "completion", "ctrl_ms_mean")  # fmt: skip
            assert all(math.isfinite(res.metrics[k]) for k in core), res.metrics


PAPER_COURSES = ["straight", "lane_change", "circle", "sinusoid"]


@pytest.mark.parametrize("tracker", ["pid", "lqr", "mpc"])
@pytest.mark.parametrize("kmh", [10, 20, 35])
def test_paper_trackers_on_paper_courses_at_paper_speeds(tracker, kmh):
    """pid, lqr and mpc at their default gains on the e2o finish the paper's four courses
    at 10, 20 and 35 km/h."""
    veh = pb.load_vehicle("e2o")
    for course in PAPER_COURSES:
        trk = TRACKERS.get(tracker)({}, veh)
        spd = SPEED_CONTROLLERS.get("pid")({}, veh)
        res = pb.closed_loop(pb.load_course(course), veh, trk, spd, kmh / 3.6)
        assert res.status == "ok", (course, res.reason)
        assert res.metrics["rms_cte"] < 1.0, course
