"""Vehicle: parameters, bicycle models, actuators."""

from pathbench.model.vehicle.actuators import Powertrain, SteeringActuator
from pathbench.model.vehicle.models import BicycleModel
from pathbench.model.vehicle.params import VEHICLES, VehicleParams

__all__ = [
    "VEHICLES",
    "BicycleModel",
    "Powertrain",
    "SteeringActuator",
    "VehicleParams",
]
