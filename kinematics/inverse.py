"""Inverse kinematics of a 6-6 hexapod: strut vectors, lengths, joint angles, Jacobian, reachability.

All functions are pure and vectorised over the leading axes of ``poses``
(``(..., 7)`` XYZQUAT of ``T_base_platform``; one ``pinocchio.SE3`` counts as a ``(7,)``
pose and a list of them as an ``(N, 7)`` batch, docs/conventions.md). Anchors may be shared
by two legs (6-3 and 3-3 layouts). Leg ``i`` joins base anchor
``a_i`` (base frame) to platform anchor ``b_i`` (platform frame); its strut
vector is ``s_i = p + R b_i - a_i`` and its length ``L_i = |s_i|``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from kinematics.errors import GeometryError, KinematicsError
from kinematics.se3 import xyzquat_to_rt


def _anchors(arr: np.ndarray, name: str) -> np.ndarray:
    a = np.asarray(arr, dtype=float)
    if a.shape != (6, 3):
        raise GeometryError(f"{name}: expected shape (6, 3) in m, got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise GeometryError(f"{name}: non-finite anchor coordinate; expected finite m")
    return a


def strut_vectors(
    base_anchors: np.ndarray, platform_anchors: np.ndarray, poses: np.ndarray
) -> np.ndarray:
    """Strut vectors ``s_i = p + R b_i - a_i`` in the base frame, shape ``(..., 6, 3)`` [m]."""
    a = _anchors(base_anchors, "base_anchors")
    b = _anchors(platform_anchors, "platform_anchors")
    R, p = xyzquat_to_rt(poses)
    return p[..., None, :] + np.einsum("...jk,ik->...ij", R, b) - a


def strut_lengths(
    base_anchors: np.ndarray, platform_anchors: np.ndarray, poses: np.ndarray
) -> np.ndarray:
    """Strut lengths ``L_i`` of each pose, shape ``(..., 6)`` [m]."""
    return np.linalg.norm(strut_vectors(base_anchors, platform_anchors, poses), axis=-1)


def strut_directions(
    base_anchors: np.ndarray, platform_anchors: np.ndarray, poses: np.ndarray
) -> np.ndarray:
    """Unit strut directions ``u_i = s_i / L_i`` (base to platform), shape ``(..., 6, 3)``."""
    s = strut_vectors(base_anchors, platform_anchors, poses)
    return s / np.linalg.norm(s, axis=-1, keepdims=True)


def ik_jacobian(
    base_anchors: np.ndarray, platform_anchors: np.ndarray, poses: np.ndarray
) -> np.ndarray:
    """Jacobian ``J_lengths_pose = dL/dxi``, shape ``(..., 6, 6)`` [m/m, m/rad].

    ``xi = [v, w]`` is the local tangent increment of ``T_base_platform``
    (``T' = T . exp6(xi)``, DESIGN.md). Row ``i`` is ``[R^T u_i, b_i x R^T u_i]``:
    a local translation ``v`` moves anchor ``i`` by ``R v`` and a local rotation
    ``w`` by ``R (w x b_i)``, both projected on the strut direction.
    """
    b = _anchors(platform_anchors, "platform_anchors")
    R, _ = xyzquat_to_rt(poses)
    u = strut_directions(base_anchors, platform_anchors, poses)
    u_local = np.einsum("...kj,...ik->...ij", R, u)  # R^T u_i
    return np.concatenate([u_local, np.cross(b, u_local)], axis=-1)


def leg_frame_rotations(home_directions: np.ndarray) -> np.ndarray:
    """Rotations ``(6, 3, 3)`` of the leg frames at the base: z along each home strut direction.

    The universal joint of leg ``i`` is mounted in this frame, so its two angles
    are zero at home and its cone limit is measured from the frame's z axis.
    """
    z = np.asarray(home_directions, dtype=float)
    z = z / np.linalg.norm(z, axis=-1, keepdims=True)
    ref = np.where(np.abs(z[:, 2:3]) > 0.99, [[1.0, 0.0, 0.0]], [[0.0, 0.0, 1.0]])
    x = np.cross(ref, z)
    x /= np.linalg.norm(x, axis=-1, keepdims=True)
    y = np.cross(z, x)
    return np.stack([x, y, z], axis=-1)


def universal_joint_angles(directions: np.ndarray, leg_rotations: np.ndarray) -> np.ndarray:
    """Angles ``(..., 6, 2)`` [rad] of the base universal joints (revolute x, then revolute y).

    Solves ``Rx(t1) Ry(t2) e_z = R_leg^T u`` for each strut direction ``u``.
    """
    u_leg = np.einsum("ikj,...ik->...ij", leg_rotations, directions)
    t2 = np.arcsin(np.clip(u_leg[..., 0], -1.0, 1.0))
    t1 = np.arctan2(-u_leg[..., 1], u_leg[..., 2])
    return np.stack([t1, t2], axis=-1)


@dataclass(frozen=True, eq=False)
class StrutLimits:
    """Stroke and passive-joint cone limits of the six legs.

    Attributes
    ----------
    length_min, length_max : float
        Strut stroke [m] (joint centre to joint centre).
    base_cone_rad, platform_cone_rad : float
        Half-angles [rad] of the base and platform joint cones, measured from
        each leg's home direction (``base_axes`` in the base frame,
        ``platform_axes`` in the platform frame).
    base_axes, platform_axes : ndarray, shape (6, 3)
        Unit home strut directions in the base and platform frames.
    """

    length_min: float
    length_max: float
    base_cone_rad: float
    platform_cone_rad: float
    base_axes: np.ndarray
    platform_axes: np.ndarray

    def __post_init__(self) -> None:
        if not (np.isfinite(self.length_min) and self.length_min > 0):
            raise GeometryError(f"length_min: {self.length_min!r} m; expected a finite value > 0")
        if not (np.isfinite(self.length_max) and self.length_max > self.length_min):
            raise GeometryError(
                f"length_max: {self.length_max!r} m; expected > length_min = {self.length_min!r} m"
            )
        for name in ("base_cone_rad", "platform_cone_rad"):
            value = getattr(self, name)
            if not (0 < value < np.pi / 2):
                raise GeometryError(f"{name}: {value!r} rad; expected in (0, pi/2)")
        for name in ("base_axes", "platform_axes"):
            axes = np.array(getattr(self, name), dtype=float)
            if axes.shape != (6, 3):
                raise GeometryError(f"{name}: expected shape (6, 3), got {axes.shape}")
            axes /= np.linalg.norm(axes, axis=-1, keepdims=True)
            axes.setflags(write=False)
            object.__setattr__(self, name, axes)


def joint_cone_angles(
    base_anchors: np.ndarray, platform_anchors: np.ndarray, poses: np.ndarray, limits: StrutLimits
) -> tuple[np.ndarray, np.ndarray]:
    """Deflection angles [rad] of the base and platform joints from their home axes, each ``(..., 6)``."""
    R, _ = xyzquat_to_rt(poses)
    u = strut_directions(base_anchors, platform_anchors, poses)
    u_platform = np.einsum("...kj,...ik->...ij", R, u)
    base = np.arccos(np.clip(np.einsum("...ij,ij->...i", u, limits.base_axes), -1, 1))
    platform = np.arccos(
        np.clip(np.einsum("...ij,ij->...i", u_platform, limits.platform_axes), -1, 1)
    )
    return base, platform


def reachable_mask(
    base_anchors: np.ndarray, platform_anchors: np.ndarray, poses: np.ndarray, limits: StrutLimits
) -> np.ndarray:
    """Boolean mask ``(...,)``: True where every stroke and joint-cone limit holds. Never raises on limits."""
    lengths = strut_lengths(base_anchors, platform_anchors, poses)
    base, platform = joint_cone_angles(base_anchors, platform_anchors, poses, limits)
    ok = (lengths >= limits.length_min) & (lengths <= limits.length_max)
    ok &= (base <= limits.base_cone_rad) & (platform <= limits.platform_cone_rad)
    return np.all(ok, axis=-1)


def check_reachable(
    base_anchors: np.ndarray, platform_anchors: np.ndarray, poses: np.ndarray, limits: StrutLimits
) -> np.ndarray:
    """Return the strut lengths ``(..., 6)`` [m]; raise ``KinematicsError`` at the first violated limit.

    The message names the pose index (for a batch), the leg (1..6), the value
    and the limit, e.g. ``pose 3, leg 2: length 1.4123 m > length_max 1.35 m``.
    """
    lengths = strut_lengths(base_anchors, platform_anchors, poses)
    base, platform = joint_cone_angles(base_anchors, platform_anchors, poses, limits)
    checks = (
        (lengths < limits.length_min, lengths, "length", "<", "length_min", limits.length_min, "m"),
        (lengths > limits.length_max, lengths, "length", ">", "length_max", limits.length_max, "m"),
        (base > limits.base_cone_rad, base, "base joint angle", ">", "base_cone_rad",
         limits.base_cone_rad, "rad"),
        (platform > limits.platform_cone_rad, platform, "platform joint angle", ">",
         "platform_cone_rad", limits.platform_cone_rad, "rad"),
    )
    for bad, values, what, op, limit_name, limit, unit in checks:
        if np.any(bad):
            index = tuple(int(k) for k in np.argwhere(bad)[0])
            pose_index = index[:-1]
            where = ""
            if pose_index:
                where = f"pose {pose_index[0] if len(pose_index) == 1 else list(pose_index)}, "
            raise KinematicsError(
                f"{where}leg {index[-1] + 1}: {what} {values[index]:.6g} {unit} {op} "
                f"{limit_name} {limit:.6g} {unit}"
            )
    return lengths
