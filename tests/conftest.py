"""Shared fixtures."""

from __future__ import annotations

import pytest

import pathbench as pb
from pathbench.speed import SPEED_CONTROLLERS
from pathbench.trackers import TRACKERS


@pytest.fixture(scope="session")
def e2o() -> pb.VehicleParams:
    return pb.load_vehicle("e2o")


def run(course, vehicle, tracker="stanley", kmh=10.0, tparams=None, **settings):
    """One closed-loop run with the PID speed controller."""
    veh = vehicle
    cfg = pb.SimSettings(**settings)
    trk = TRACKERS.get(tracker)(tparams or {}, veh, cfg.steps_per_control * cfg.dt)
    spd = SPEED_CONTROLLERS.get("pid")({}, veh)
    return pb.simulate(pb.load_course(course), veh, trk, spd, kmh / 3.6, cfg)
