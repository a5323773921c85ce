"""Descriptions: vehicle and controller TOML, trajectory CSV, parsed once into frozen objects."""

from .controller import (Actuator, Controller, FilterSection, GainSchedule, Requirements,
                         load_controller)
from .controller_writer import dump_controller
from .margin_requirements import MarginDeficits, MarginRequirements
from .trajectory import Trajectory, load_trajectory
from .vehicle import (Aero, BendingTable, Engine, Fins, PROPELLANT_VISCOSITY, Provenance,
                      Structure, Tank, Vehicle, load_vehicle)

__all__ = ["Trajectory", "load_trajectory", "Vehicle", "load_vehicle", "Structure", "Tank",
           "Engine", "Fins", "Aero", "BendingTable", "Provenance", "PROPELLANT_VISCOSITY",
           "Controller", "load_controller", "GainSchedule", "FilterSection", "Actuator",
           "Requirements", "dump_controller", "MarginRequirements", "MarginDeficits"]
