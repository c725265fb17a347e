"""Differential kinematics: the forward-kinematics Jacobian and singularity measures.

The forward Jacobian ``J_pose_lengths = dxi/dL`` is the inverse of the
inverse-kinematics Jacobian (implicit function theorem on ``L(T) = L``); this
module is the one place that inverts it.
"""

from __future__ import annotations

import numpy as np

from kinematics.errors import KinematicsError
from kinematics.inverse import ik_jacobian


def fk_jacobian(
    base_anchors: np.ndarray, platform_anchors: np.ndarray, poses: np.ndarray
) -> np.ndarray:
    """Jacobian ``dxi/dL`` ``(..., 6, 6)`` [m/m, rad/m] of the local pose increment w.r.t. strut lengths.

    Raises ``KinematicsError`` where the IK Jacobian is singular (a singular pose).
    """
    J = ik_jacobian(base_anchors, platform_anchors, poses)
    try:
        return np.linalg.inv(J)
    except np.linalg.LinAlgError as exc:
        raise KinematicsError("fk_jacobian: IK Jacobian is singular at this pose") from exc


def dimensionless_jacobian(J: np.ndarray, length_scale: float) -> np.ndarray:
    """IK Jacobians ``(..., 6, 6)`` with the rotation columns divided by ``length_scale``.

    ``J`` maps ``[v, w]`` [length, rad] to lengths; dividing its rotation columns by the
    machine's length scale ``ℓ`` (:func:`kinematics.model_anchors.anchor_length_scale`)
    gives the map from ``[v/ℓ, w]`` to ``L/ℓ``, whose condition number does not depend on
    the length unit. The forward solver's ``κ_F`` is the Frobenius condition number of it.
    """
    if not (np.isfinite(length_scale) and length_scale > 0):
        raise KinematicsError(f"length_scale: {length_scale!r}; expected a finite value > 0")
    out = np.array(J, dtype=float)
    out[..., 3:] /= length_scale
    return out


def singularity_measures(
    J: np.ndarray, length_scale: float | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Condition number and smallest singular value of Jacobians ``(..., 6, 6)``, each ``(...,)``.

    Translation and rotation columns have different units: without ``length_scale`` compare
    these values only between poses of the same machine in the same unit; with it the
    measures are those of :func:`dimensionless_jacobian` (unit-free, comparable across machines).
    """
    if length_scale is not None:
        J = dimensionless_jacobian(J, length_scale)
    s = np.linalg.svd(np.asarray(J, dtype=float), compute_uv=False)
    smallest = s[..., -1]
    with np.errstate(divide="ignore"):
        condition = np.where(smallest > 0, s[..., 0] / np.where(smallest > 0, smallest, 1), np.inf)
    return condition, smallest
