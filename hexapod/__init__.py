"""The hexapod machine and application: geometry, Pinocchio model, twin, pipeline, viewer, budgets.

Public entry points::

    from hexapod import Hexapod, HexapodGeometry
    hexapod = Hexapod.default()          # the shipped machine
    q = hexapod.configuration(pose)      # full Pinocchio configuration of a platform pose
"""

from hexapod.actuators import ActuatorConvention
from hexapod.errors import (
    ConfigError,
    DataError,
    EstimationError,
    GeometryError,
    HexapodError,
    KinematicsError,
    ModelError,
)
from hexapod.geometry import HexapodGeometry
from hexapod.model import Closure, Hexapod, shipped_urdf_path

__all__ = [
    "ActuatorConvention",
    "Closure",
    "ConfigError",
    "DataError",
    "EstimationError",
    "GeometryError",
    "Hexapod",
    "HexapodError",
    "HexapodGeometry",
    "KinematicsError",
    "ModelError",
    "shipped_urdf_path",
]
