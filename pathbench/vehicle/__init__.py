"""Vehicle: parameters, bicycle models, actuators."""

from pathbench.vehicle.actuators import Powertrain, SteeringActuator
from pathbench.vehicle.models import BicycleModel
from pathbench.vehicle.params import VEHICLES, VehicleParams

__all__ = [
    "VEHICLES",
    "BicycleModel",
    "Powertrain",
    "SteeringActuator",
    "VehicleParams",
]
