"""Length units at the edges: the factor that turns a user's table into metres.

Everything inside the project is SI; functions that read a user's numbers take
``units=`` and convert once, here. Poses as users write them (``X Y Z`` in their unit and
three Euler angles in their convention) convert with :func:`pose_from_table` and
:func:`pose_to_table`.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from hexapod.errors import ConfigError, DataError
from kinematics.euler import from_euler, to_euler
from kinematics.se3 import as_xyzquat

#: Metres per unit.
LENGTH_UNITS: dict[str, float] = {
    "m": 1.0,
    "mm": 1e-3,
    "um": 1e-6,
    "inch": 0.0254,
}


def length_factor(units: str) -> float:
    """Metres per ``units`` (one of :data:`LENGTH_UNITS`); ``ConfigError`` otherwise."""
    try:
        return LENGTH_UNITS[units]
    except (KeyError, TypeError):
        raise ConfigError(f"units: {units!r}; expected one of {sorted(LENGTH_UNITS)}") from None


def pose_from_table(
    values: np.ndarray, *, seq: str, units: str, degrees: bool = True
) -> np.ndarray:
    """XYZQUAT poses ``(..., 7)`` [m] of user pose rows ``(..., 6)`` ``[x, y, z, a1, a2, a3]``.

    Translations in ``units``, Euler angles in the convention ``seq`` (scipy's: upper case
    intrinsic, lower case extrinsic; :mod:`kinematics.euler`), degrees unless ``degrees=False``.
    """
    v = np.asarray(values, dtype=float)
    if v.shape[-1:] != (6,):
        raise DataError(f"values: shape {v.shape}; expected (..., 6) [x, y, z, a1, a2, a3]")
    return from_euler(seq, v[..., 3:], length_factor(units) * v[..., :3], degrees=degrees)


def pose_to_table(
    poses: np.ndarray | pin.SE3, *, seq: str, units: str, degrees: bool = True
) -> np.ndarray:
    """Inverse of :func:`pose_from_table`: rows ``(..., 6)`` of poses (XYZQUAT ``(..., 7)`` or SE3)."""
    x = as_xyzquat(poses)
    return np.concatenate(
        [x[..., :3] / length_factor(units), to_euler(seq, x, degrees=degrees)], axis=-1
    )
