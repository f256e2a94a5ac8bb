"""Every registered tracker on every course at 10 km/h finishes with status ok."""

from __future__ import annotations

import math

import pytest

import pathbench as pb
from pathbench.courses import course_names
from pathbench.speed import SPEED_CONTROLLERS
from pathbench.trackers import TRACKERS


@pytest.mark.parametrize("vehicle", pb.VEHICLES.names())
@pytest.mark.parametrize("tracker", TRACKERS.names())
def test_every_tracker_every_course(vehicle, tracker):
    veh = pb.load_vehicle(vehicle)
    for course in course_names():
        for speed in SPEED_CONTROLLERS.names():
            trk = TRACKERS.get(tracker)({}, veh)
            spd = SPEED_CONTROLLERS.get(speed)({}, veh)
            res = pb.simulate(pb.load_course(course), veh, trk, spd, 10 / 3.6)
            assert res.status == "ok", (course, speed, res.reason)
            assert res.metrics["max_abs_cte"] < 0.5, course
            assert all(
                math.isfinite(v)
                for k, v in res.metrics.items()
                if k not in ("ss_cte", "settle_distance")
            )
