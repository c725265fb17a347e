"""Batched SE(3) conversions between XYZQUAT arrays, rotation matrices and ``pinocchio.SE3``.

Poses are stored as ``(..., 7)`` arrays in Pinocchio's XYZQUAT order
``[x, y, z, qx, qy, qz, qw]`` (translation in m, unit quaternion, scalar last).
The helpers here are vectorised over every leading axis; no loop over poses.
Every function that takes poses also takes one ``pinocchio.SE3`` (as a ``(7,)`` pose) or a
list of them (as an ``(N, 7)`` batch): see docs/conventions.md.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from kinematics.errors import KinematicsError

#: Relative tolerance on the quaternion norm before a pose is called invalid.
QUATERNION_NORM_TOLERANCE = 1e-6


def _as_pose_array(poses: np.ndarray, name: str = "poses") -> np.ndarray:
    # one pose type convention: a pinocchio.SE3 is a (7,) pose, a sequence of them an (N, 7) batch
    if isinstance(poses, pin.SE3):
        return se3_to_xyzquat(poses)
    if isinstance(poses, list | tuple) and poses and all(isinstance(T, pin.SE3) for T in poses):
        return np.stack([se3_to_xyzquat(T) for T in poses])
    arr = np.asarray(poses, dtype=float)
    if arr.shape[-1:] != (7,):
        raise KinematicsError(f"{name}: expected shape (..., 7) XYZQUAT, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        bad = np.argwhere(~np.isfinite(arr))[0]
        raise KinematicsError(f"{name}{list(bad)}: non-finite value; expected finite XYZQUAT")
    norm = np.linalg.norm(arr[..., 3:], axis=-1)
    if np.any(np.abs(norm - 1.0) > QUATERNION_NORM_TOLERANCE):
        worst = float(norm.flat[np.argmax(np.abs(norm - 1.0))])
        raise KinematicsError(
            f"{name}: quaternion norm {worst:.9g}; expected 1 within {QUATERNION_NORM_TOLERANCE:g}"
        )
    return arr


def quaternion_to_matrix(quaternions: np.ndarray) -> np.ndarray:
    """Rotation matrices ``(..., 3, 3)`` of unit quaternions ``(..., 4)`` ``[qx, qy, qz, qw]``."""
    q = np.asarray(quaternions, dtype=float)
    x, y, z, w = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    R = np.empty((*q.shape[:-1], 3, 3))
    R[..., 0, 0] = 1 - 2 * (y * y + z * z)
    R[..., 0, 1] = 2 * (x * y - z * w)
    R[..., 0, 2] = 2 * (x * z + y * w)
    R[..., 1, 0] = 2 * (x * y + z * w)
    R[..., 1, 1] = 1 - 2 * (x * x + z * z)
    R[..., 1, 2] = 2 * (y * z - x * w)
    R[..., 2, 0] = 2 * (x * z - y * w)
    R[..., 2, 1] = 2 * (y * z + x * w)
    R[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return R


def matrix_to_quaternion(R: np.ndarray) -> np.ndarray:
    """Unit quaternions ``(..., 4)`` ``[qx, qy, qz, qw]`` with ``qw >= 0`` of rotations ``(..., 3, 3)``."""
    R = np.asarray(R, dtype=float)
    # Shepperd's method, picking the numerically largest pivot per matrix.
    trace = R[..., 0, 0] + R[..., 1, 1] + R[..., 2, 2]
    pivots = np.stack([R[..., 0, 0], R[..., 1, 1], R[..., 2, 2], trace], axis=-1)
    choice = np.argmax(pivots, axis=-1)
    q = np.empty((*R.shape[:-2], 4))
    cases = [
        (0, (1 + 2 * R[..., 0, 0] - trace), (R[..., 0, 1] + R[..., 1, 0]),
         (R[..., 0, 2] + R[..., 2, 0]), (R[..., 2, 1] - R[..., 1, 2])),
        (1, (R[..., 0, 1] + R[..., 1, 0]), (1 + 2 * R[..., 1, 1] - trace),
         (R[..., 1, 2] + R[..., 2, 1]), (R[..., 0, 2] - R[..., 2, 0])),
        (2, (R[..., 0, 2] + R[..., 2, 0]), (R[..., 1, 2] + R[..., 2, 1]),
         (1 + 2 * R[..., 2, 2] - trace), (R[..., 1, 0] - R[..., 0, 1])),
        (3, (R[..., 2, 1] - R[..., 1, 2]), (R[..., 0, 2] - R[..., 2, 0]),
         (R[..., 1, 0] - R[..., 0, 1]), (1 + trace)),
    ]
    for index, qx, qy, qz, qw in cases:
        mask = choice == index
        q[mask] = np.stack([qx, qy, qz, qw], axis=-1)[mask]
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    return np.where(q[..., 3:4] < 0, -q, q)


def xyzquat_to_rt(poses: np.ndarray | pin.SE3) -> tuple[np.ndarray, np.ndarray]:
    """Split XYZQUAT poses ``(..., 7)`` into rotations ``(..., 3, 3)`` and translations ``(..., 3)`` [m]."""
    arr = _as_pose_array(poses)
    return quaternion_to_matrix(arr[..., 3:]), arr[..., :3].copy()


def rt_to_xyzquat(R: np.ndarray, p: np.ndarray) -> np.ndarray:
    """XYZQUAT poses ``(..., 7)`` from rotations ``(..., 3, 3)`` and translations ``(..., 3)`` [m]."""
    return np.concatenate([np.asarray(p, dtype=float), matrix_to_quaternion(R)], axis=-1)


def se3_to_xyzquat(T: pin.SE3) -> np.ndarray:
    """XYZQUAT ``(7,)`` of one ``pinocchio.SE3`` (quaternion with ``qw >= 0``)."""
    return rt_to_xyzquat(T.rotation, T.translation)


def xyzquat_to_se3(pose: np.ndarray) -> pin.SE3:
    """``pinocchio.SE3`` of one XYZQUAT pose ``(7,)``; the quaternion must be of unit norm."""
    arr = _as_pose_array(pose, "pose")
    if arr.shape != (7,):
        raise KinematicsError(f"pose: expected shape (7,), got {arr.shape}")
    R, p = quaternion_to_matrix(arr[3:]), arr[:3]
    return pin.SE3(R, p)


def as_xyzquat(pose: pin.SE3 | np.ndarray | list[pin.SE3]) -> np.ndarray:
    """Accept a ``pinocchio.SE3``, a list of them or XYZQUAT ``(..., 7)``; return validated XYZQUAT."""
    return _as_pose_array(pose, "pose")


def like_input(poses: np.ndarray, template: object) -> np.ndarray | pin.SE3 | list[pin.SE3]:
    """XYZQUAT ``poses`` returned in the type of ``template``: SE3 in, SE3 out; list in, list out."""
    if isinstance(template, pin.SE3):
        return xyzquat_to_se3(np.asarray(poses).reshape(7))
    if isinstance(template, list | tuple) and template and isinstance(template[0], pin.SE3):
        return [xyzquat_to_se3(x) for x in np.asarray(poses).reshape(-1, 7)]
    return poses
