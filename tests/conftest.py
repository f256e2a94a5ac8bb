"""Shared fixtures."""

from __future__ import annotations

import sys

import pytest

import pathbench as pb
from pathbench.core.registry import Registry


def _import_everything() -> None:
    """Import every module of pathbench before the first test, so that every registry and
    every built-in entry exists when a test's snapshot is taken: a registry first made, or
    a built-in first registered, inside a test would be lost (or a plugin's entry kept) when
    that test's snapshot is put back."""
    import importlib
    import pkgutil

    for mod in pkgutil.walk_packages(pb.__path__, "pathbench."):
        if not mod.name.endswith("__main__"):
            importlib.import_module(mod.name)


_import_everything()


@pytest.fixture(autouse=True)
def _isolated_registries():
    """Every test starts from the registries as they were and leaves them so: a plugin a
    test loads (its trackers, courses, metrics, sections) is gone for the next one."""

    snaps = [(r, r.snapshot()) for r in Registry.instances()]
    plugins = {m for m in sys.modules if m.startswith("pathbench_plugin_")}
    yield
    for reg, snap in snaps:
        reg.restore(snap)
    for m in [m for m in sys.modules if m.startswith("pathbench_plugin_") and m not in plugins]:
        del sys.modules[m]


@pytest.fixture(scope="session")
def e2o() -> pb.VehicleParams:
    return pb.load_vehicle("e2o")


def run(course, vehicle, tracker="stanley", kmh=10.0, tparams=None, **settings):
    """One closed-loop run with the PID speed controller."""
    spec = pb.RunSpec.create(course=course, speed_kmh=kmh, tracker=tracker,
                             tracker_params=tparams, vehicle=vehicle, sim=settings)  # fmt: skip
    return pb.simulate(spec)
