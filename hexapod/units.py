"""Poses in a user's units: XYZ in a length unit and three Euler angles.

Everything inside the project is SI; functions that read a user's numbers take
``units=`` and convert once, with the length factors of the edge rules
(:data:`hexapod.edge_rules.LENGTH_UNITS`, :func:`length_factor`, re-exported
here). Poses as users write them (``X Y Z`` in their unit and three Euler
angles in their convention) convert with :func:`pose_from_table` and
:func:`pose_to_table`.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from hexapod.edge_rules.units import LENGTH_UNITS, length_factor
from hexapod.errors import DataError
from kinematics.euler import from_euler, to_euler
from kinematics.se3 import as_xyzquat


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


__all__ = ["LENGTH_UNITS", "length_factor", "pose_from_table", "pose_to_table"]
