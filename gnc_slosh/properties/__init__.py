"""Properties layer: frozen-time mass properties and slosh parameters along a trajectory."""

from .frozen_time import flight_point, frozen_time_properties, propellant_mass
from .records import (AeroForces, BendingModes, FlightConditions, FrozenTimeProperties,
                      RigidBody, SloshModes)

__all__ = ["FrozenTimeProperties", "frozen_time_properties", "flight_point", "propellant_mass",
           "FlightConditions", "RigidBody", "AeroForces", "SloshModes", "BendingModes"]
