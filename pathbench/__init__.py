"""pathbench: a reproducible benchmark of path-tracking controllers for car-like vehicles."""

__version__ = "0.2.0"

from pathbench import speed as _speed  # noqa: F401  (registers speed controllers)
from pathbench import trackers as _trackers  # noqa: F401  (registers trackers)
from pathbench.courses import COURSES, load_course
from pathbench.metrics import METRICS
from pathbench.path import Path
from pathbench.sim import SimResult, SimSettings, simulate
from pathbench.speed.base import SPEED_CONTROLLERS
from pathbench.trackers.base import TRACKERS
from pathbench.vehicle.params import VEHICLES, VehicleParams, load_vehicle

__all__ = [
    "COURSES",
    "METRICS",
    "SPEED_CONTROLLERS",
    "TRACKERS",
    "VEHICLES",
    "Path",
    "SimResult",
    "SimSettings",
    "VehicleParams",
    "__version__",
    "load_course",
    "load_vehicle",
    "simulate",
]
