"""What an accelerometer on an inclined, swinging strut measures, and its correction (strut-end motion).

Leg ``i`` runs from the base anchor ``a_i`` to the platform anchor
``P_i = p + R b_i``; ``P_i = a_i + L_i u_i`` with ``|u_i| = 1``. Differentiating
twice and using ``u·u̇ = 0`` and ``u·ü = −|u̇|²``:

    u · P̈ = L̈ − L |u̇|²

An accelerometer at the strut end, its axis along the strut, senses the
specific force ``u · (P̈ − g)`` (``g`` the gravity vector, ``(0, 0, −9.81)``
m/s² in a z-up base frame), so

    reading = L̈ + c,    c = −L |u̇|² − u · g

The strut filters model ``L̈`` (plus bias and structural mode), so the
estimator subtracts ``c`` from each reading. ``c`` depends on the pose (gravity
along a strut that tilts as the platform moves: it swings by 0.064 m/s² over
the default 20 mm circle of the default machine) and on the platform velocity
(the centripetal term, 4.5e-3 m/s² RMS on that circle).

Platform motion uses the names of :class:`hexapod.twin.toolpath.Trajectory`:
origin velocity and acceleration in the base frame, angular velocity and
acceleration in the platform (body) frame (``Ṙ = R [ω]×``).
"""

from __future__ import annotations

import numpy as np

from estimation.sensors.units import STANDARD_GRAVITY
from kinematics.differential import fk_jacobian
from kinematics.inverse import strut_vectors
from kinematics.se3 import xyzquat_to_rt

#: Gravity in the base frame (z up) [m/s²].
GRAVITY_BASE = np.array([0.0, 0.0, -STANDARD_GRAVITY])


def anchor_motion(
    platform_anchors: np.ndarray,
    poses: np.ndarray,
    velocity: np.ndarray,
    omega: np.ndarray,
    acceleration: np.ndarray | None = None,
    alpha: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray | None]:
    """Velocity and acceleration of the platform anchors in the base frame.

    ``Ṗ_i = ṗ + R (ω × b_i)`` and ``P̈_i = p̈ + R (α × b_i + ω × (ω × b_i))``.

    Parameters
    ----------
    platform_anchors
        ``(6, 3)`` anchors ``b_i`` in the platform frame [m].
    poses
        ``(..., 7)`` XYZQUAT of ``T_base_platform``.
    velocity, omega
        ``(..., 3)`` origin velocity (base frame) [m/s], body angular velocity [rad/s].
    acceleration, alpha
        ``(..., 3)`` origin acceleration (base frame) [m/s²], body angular
        acceleration [rad/s²]; both or neither.

    Returns
    -------
    P_dot, P_ddot
        ``(..., 6, 3)`` [m/s] and [m/s²] (``None`` without accelerations).
    """
    R, _ = xyzquat_to_rt(poses)
    b = np.asarray(platform_anchors, dtype=float)
    w = np.asarray(omega, dtype=float)[..., None, :]
    wb = np.cross(w, b)
    P_dot = np.asarray(velocity, dtype=float)[..., None, :] + np.einsum("...jk,...ik->...ij", R, wb)
    if acceleration is None or alpha is None:
        return P_dot, None
    body = np.cross(np.asarray(alpha, dtype=float)[..., None, :], b) + np.cross(w, wb)
    P_ddot = np.asarray(acceleration, dtype=float)[..., None, :] + np.einsum(
        "...jk,...ik->...ij", R, body
    )
    return P_dot, P_ddot


def strut_rates(
    base_anchors: np.ndarray,
    platform_anchors: np.ndarray,
    poses: np.ndarray,
    P_dot: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Lengths, directions and their rates from the anchor velocities.

    Returns
    -------
    L, u, L_dot, u_dot
        ``(..., 6)`` [m], ``(..., 6, 3)``, ``(..., 6)`` [m/s], ``(..., 6, 3)`` [1/s];
        ``L̇ = u·Ṗ`` and ``u̇ = (Ṗ − L̇ u) / L``.
    """
    s = strut_vectors(base_anchors, platform_anchors, poses)
    L = np.linalg.norm(s, axis=-1)
    u = s / L[..., None]
    L_dot = np.einsum("...ij,...ij->...i", u, P_dot)
    u_dot = (P_dot - L_dot[..., None] * u) / L[..., None]
    return L, u, L_dot, u_dot


def coupling_from_rates(
    L: np.ndarray, u: np.ndarray, u_dot: np.ndarray, gravity: np.ndarray = GRAVITY_BASE
) -> np.ndarray:
    """The part of each axial reading that is not ``L̈``: ``c = −L|u̇|² − u·g``, ``(..., 6)`` [m/s²]."""
    centripetal = -L * (u_dot * u_dot).sum(axis=-1)
    return centripetal - u @ np.asarray(gravity, dtype=float)


def axial_specific_force(
    base_anchors: np.ndarray,
    platform_anchors: np.ndarray,
    poses: np.ndarray,
    velocity: np.ndarray,
    omega: np.ndarray,
    acceleration: np.ndarray,
    alpha: np.ndarray,
    gravity: np.ndarray = GRAVITY_BASE,
) -> tuple[np.ndarray, np.ndarray]:
    """True axial specific force ``u·(P̈ − g)`` at each strut end, and ``c``.

    Shapes as in :func:`anchor_motion`; returns ``(f, c)``, each ``(..., 6)``
    [m/s²], with ``f = L̈ + c`` exactly (a test checks this against a
    finite-difference ``L̈``).
    """
    P_dot, P_ddot = anchor_motion(platform_anchors, poses, velocity, omega, acceleration, alpha)
    assert P_ddot is not None
    L, u, _, u_dot = strut_rates(base_anchors, platform_anchors, poses, P_dot)
    g = np.asarray(gravity, dtype=float)
    f = np.einsum("...ij,...ij->...i", u, P_ddot - g)
    return f, coupling_from_rates(L, u, u_dot, g)


def transverse_specific_force(
    base_anchors: np.ndarray,
    platform_anchors: np.ndarray,
    poses: np.ndarray,
    P_ddot: np.ndarray,
    gravity: np.ndarray = GRAVITY_BASE,
) -> np.ndarray:
    """Specific force across each strut in its vertical plane, ``(..., 6)`` [m/s²].

    The direction is ``e = (ẑ − u_z u) / |ẑ − u_z u|`` (up-hill across the
    strut), where a sensor tilted by ``β`` toward ``e`` leaks
    ``sin β · e·(P̈ − g)`` into its reading. A vertical strut has no such
    plane; ``x̂`` stands in for it.
    """
    s = strut_vectors(base_anchors, platform_anchors, poses)
    u = s / np.linalg.norm(s, axis=-1, keepdims=True)
    z = np.array([0.0, 0.0, 1.0])
    e = z - u[..., 2:3] * u
    norm = np.linalg.norm(e, axis=-1, keepdims=True)
    e = np.where(norm > 1e-9, e / np.maximum(norm, 1e-300), np.array([1.0, 0.0, 0.0]))
    return np.einsum("...ij,...ij->...i", e, P_ddot - np.asarray(gravity, dtype=float))


def anchor_skews(platform_anchors: np.ndarray) -> np.ndarray:
    """``(6, 3, 3)`` matrices ``[b_i]×`` (so ``b_i × w = [b_i]× w``) of the platform anchors."""
    b = np.asarray(platform_anchors, dtype=float)
    out = np.zeros((6, 3, 3))
    out[:, 0, 1], out[:, 0, 2], out[:, 1, 2] = -b[:, 2], b[:, 1], -b[:, 0]
    out[:, 1, 0], out[:, 2, 0], out[:, 2, 1] = b[:, 2], -b[:, 1], b[:, 0]
    return out


def coupling_from_twist_inputs(
    R: np.ndarray,
    L: np.ndarray,
    u: np.ndarray,
    J_inv: np.ndarray,
    b_skews: np.ndarray,
    L_dot: np.ndarray,
    dt: float = 0.0,
    gravity: np.ndarray = GRAVITY_BASE,
) -> np.ndarray:
    """The estimator's correction ``c`` ``(..., 6)`` [m/s²] from a pose's kinematics and strut rates.

    The platform twist is not measured; it follows from the strut rates
    through the inverse IK Jacobian, ``[v, ω] = J⁻¹ L̇`` (local tangent), so
    ``ṗ = R v`` and ``Ṗ_i = R (v + ω × b_i)``. With ``dt > 0`` the strut
    directions are advanced by ``u̇ dt``: the estimator has the pose of the
    previous sample, and at 0.2 rad/s a one-sample lag would cost
    ``g·ω·dt ≈ 2 mg`` on the gravity term.

    Parameters
    ----------
    R
        ``(..., 3, 3)`` platform rotation.
    L, u
        ``(..., 6)`` strut lengths [m] and ``(..., 6, 3)`` unit directions at the pose.
    J_inv
        ``(..., 6, 6)`` inverse of the IK Jacobian ``J_lengths_pose`` at the pose.
    b_skews
        ``(6, 3, 3)`` from :func:`anchor_skews`.
    L_dot
        ``(..., 6)`` strut rates [m/s].
    dt
        Time from the pose to the sample being corrected [s].
    """
    # matmul rather than einsum: this runs once per sample in the estimator,
    # where einsum's parsing costs more than the arithmetic.
    twist = np.matmul(J_inv, L_dot[..., None])[..., 0]
    # ω × b_i = −[b_i]× ω; the body-frame anchor velocity is v + ω × b_i.
    local = twist[..., None, :3] - np.matmul(b_skews, twist[..., None, 3:, None])[..., 0]
    P_dot = local @ np.swapaxes(R, -1, -2)
    L_rate = (u * P_dot).sum(axis=-1)
    u_dot = (P_dot - L_rate[..., None] * u) / L[..., None]
    if dt > 0.0:
        u = u + u_dot * dt
        u = u / np.sqrt((u * u).sum(axis=-1))[..., None]
    return coupling_from_rates(L, u, u_dot, gravity)


def coupling_from_lengths(
    base_anchors: np.ndarray,
    platform_anchors: np.ndarray,
    pose: np.ndarray,
    L_dot: np.ndarray,
    dt: float = 0.0,
    gravity: np.ndarray = GRAVITY_BASE,
    J_pose_lengths: np.ndarray | None = None,
) -> np.ndarray:
    """The correction ``c`` ``(..., 6)`` [m/s²] from poses ``(..., 7)`` and strut rates ``(..., 6)``.

    :func:`coupling_from_twist_inputs` on the kinematics of ``pose`` (XYZQUAT
    of ``T_base_platform``), the twist from :func:`kinematics.fk_jacobian` at that pose
    (or ``J_pose_lengths`` ``(..., 6, 6)``, that Jacobian when the caller has it).
    """
    R, _ = xyzquat_to_rt(pose)
    s = strut_vectors(base_anchors, platform_anchors, pose)
    L = np.linalg.norm(s, axis=-1)
    if J_pose_lengths is None:
        J_pose_lengths = fk_jacobian(base_anchors, platform_anchors, pose)
    return coupling_from_twist_inputs(R, L, s / L[..., None], J_pose_lengths,
                                      anchor_skews(platform_anchors),
                                      np.asarray(L_dot, dtype=float), dt, gravity)


__all__ = [
    "GRAVITY_BASE",
    "anchor_motion",
    "anchor_skews",
    "axial_specific_force",
    "coupling_from_lengths",
    "coupling_from_rates",
    "coupling_from_twist_inputs",
    "strut_rates",
    "transverse_specific_force",
]
