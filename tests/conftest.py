"""Shared fixtures."""

from __future__ import annotations

import pytest

import pathbench as pb


@pytest.fixture(scope="session")
def e2o() -> pb.VehicleParams:
    return pb.load_vehicle("e2o")


def run(course, vehicle, tracker="stanley", kmh=10.0, tparams=None, **settings):
    """One closed-loop run with the PID speed controller."""
    spec = pb.RunSpec.create(course=course, speed_kmh=kmh, tracker=tracker,
                             tracker_params=tparams, vehicle=vehicle, sim=settings)  # fmt: skip
    return pb.simulate(spec)
