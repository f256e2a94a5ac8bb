"""pathbench: a reproducible benchmark of path-tracking controllers for car-like vehicles.

The public names below are imported on first use (PEP 562), so ``import pathbench``
and ``pathbench --version`` load nothing heavy.
"""

from __future__ import annotations

import importlib
from typing import Any

from pathbench.core import numerics

numerics.pin()  # before anything imports NumPy: the same kernels on every CPU

__version__ = "0.2.0"

#: public name -> module that defines it
_PUBLIC = {
    "COURSES": "pathbench.model.courses",
    "Controller": "pathbench.sim.controller",
    "load_course": "pathbench.model.courses",
    "METRICS": "pathbench.sim.metrics",
    "Path": "pathbench.model.path",
    "RunSpec": "pathbench.sim.runspec",
    "SimResult": "pathbench.sim.loop",
    "simulate": "pathbench.sim.loop",
    "closed_loop": "pathbench.sim.loop",
    "SimSettings": "pathbench.sim.settings",
    "SPEED_CONTROLLERS": "pathbench.control.speed",
    "TRACKERS": "pathbench.control.trackers",
    "Tracker": "pathbench.control.trackers.base",
    "Observation": "pathbench.control.observation",
    "VEHICLES": "pathbench.model.vehicle.params",
    "VehicleParams": "pathbench.model.vehicle.params",
    "load_vehicle": "pathbench.model.vehicle_files",
}

__all__ = ["__version__", *sorted(_PUBLIC)]


def __getattr__(name: str) -> Any:
    if name in _PUBLIC:
        value = getattr(importlib.import_module(_PUBLIC[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'pathbench' has no attribute {name!r}")


def __dir__() -> list[str]:
    return list(__all__)
