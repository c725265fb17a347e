"""The hexapod machine and application: geometry, Pinocchio model, twin, pipeline, viewer, budgets.

Public entry points::

    from hexapod import Hexapod, HexapodGeometry
    hexapod = Hexapod.default()          # the shipped machine
    q = hexapod.configuration(pose)      # full Pinocchio configuration of a platform pose
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from estimation._infra.lazy import lazy_attributes

if TYPE_CHECKING:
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
    from hexapod.geometry import (
        HexapodGeometry,
    )
    from hexapod.model import (
        Closure,
        Hexapod,
        shipped_urdf_path,
    )

# Importing the package stays cheap (the command line's --help must not load the
# whole numerical stack): each name is imported from its module on first use.
_EXPORTS: dict[str, str] = {
    "ActuatorConvention": "hexapod.actuators",
    "ConfigError": "hexapod.errors",
    "DataError": "hexapod.errors",
    "EstimationError": "hexapod.errors",
    "GeometryError": "hexapod.errors",
    "HexapodError": "hexapod.errors",
    "KinematicsError": "hexapod.errors",
    "ModelError": "hexapod.errors",
    "HexapodGeometry": "hexapod.geometry",
    "Closure": "hexapod.model",
    "Hexapod": "hexapod.model",
    "shipped_urdf_path": "hexapod.model",
}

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


__getattr__, __dir__ = lazy_attributes(__name__, _EXPORTS, __all__)
