"""Poses of any frame fixed to the platform (TCP, a user's pivot), with their covariance.

The forward solver answers ``T_base_platform``. A user asks for another frame ``f``
fixed to the platform (``T_platform_f``), often seen from a reference frame other than
the base (``T_base_ref``, e.g. the pivot's neutral placement of a positioning hexapod)::

    T_ref_f = T_base_ref⁻¹ · T_base_platform · T_platform_f

Covariances are of the local error ``ξ`` (``T_true = T · exp6(ξ)``, DESIGN.md). A fixed
left factor does not change a local error; the right factor carries it by the adjoint,
``ξ_f = Ad(T_platform_f⁻¹) ξ_platform`` (:func:`kinematics.sensitivity.tcp_adjoint`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from kinematics.covariance import linear_tcp_covariance
from kinematics.differential import fk_jacobian
from kinematics.errors import KinematicsError
from kinematics.forward import ForwardSolver
from kinematics.model_anchors import ModelAnchors
from kinematics.se3 import as_xyzquat, like_input, rt_to_xyzquat, xyzquat_to_rt, xyzquat_to_se3
from kinematics.sensitivity import tcp_adjoint

_IDENTITY = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0])


def compose(T_a_b: np.ndarray | pin.SE3, T_b_c: np.ndarray | pin.SE3) -> np.ndarray:
    """``T_a_c = T_a_b · T_b_c`` for XYZQUAT batches ``(..., 7)`` (broadcast) or SE3; XYZQUAT out."""
    R1, p1 = xyzquat_to_rt(as_xyzquat(T_a_b))
    R2, p2 = xyzquat_to_rt(as_xyzquat(T_b_c))
    return rt_to_xyzquat(R1 @ R2, p1 + np.einsum("...ij,...j->...i", R1, p2))


def inverse(T_a_b: np.ndarray | pin.SE3) -> np.ndarray:
    """``T_b_a`` of XYZQUAT poses ``(..., 7)`` or one SE3; XYZQUAT out."""
    R, p = xyzquat_to_rt(as_xyzquat(T_a_b))
    Rt = np.swapaxes(R, -1, -2)
    return rt_to_xyzquat(Rt, -np.einsum("...ij,...j->...i", Rt, p))


def frame_pose(
    T_base_platform: np.ndarray | pin.SE3 | list[pin.SE3],
    T_platform_frame: np.ndarray | pin.SE3 | None = None,
    T_base_reference: np.ndarray | pin.SE3 | None = None,
) -> np.ndarray | pin.SE3 | list[pin.SE3]:
    """``T_reference_frame`` of platform poses, in the type of ``T_base_platform``.

    ``T_platform_frame`` default identity (the platform itself), ``T_base_reference``
    default identity (the base). SE3 in gives SE3 out, ``(..., 7)`` in gives ``(..., 7)``.
    """
    x = compose(T_base_platform, _IDENTITY if T_platform_frame is None else T_platform_frame)
    if T_base_reference is not None:
        x = compose(inverse(T_base_reference), x)
    return like_input(x, T_base_platform)


def frame_covariance(P_platform: np.ndarray, T_platform_frame: np.ndarray | pin.SE3) -> np.ndarray:
    """Local covariance ``(..., 6, 6)`` of a platform-fixed frame from the platform's ``(..., 6, 6)``."""
    P = np.asarray(P_platform, dtype=float)
    if P.shape[-2:] != (6, 6):
        raise KinematicsError(f"P_platform: shape {P.shape}; expected (..., 6, 6)")
    Ad = tcp_adjoint(xyzquat_to_se3(as_xyzquat(T_platform_frame)))
    return Ad @ P @ Ad.T


def named_frame(anchors: ModelAnchors, frame: str | np.ndarray | pin.SE3) -> np.ndarray:
    """``T_platform_frame`` (7,) of ``"platform"``, ``"tcp"`` (from the model) or an explicit pose.

    Any other frame of a Pinocchio model: :func:`kinematics.model_anchors.frame_in_platform`.
    """
    if isinstance(frame, str):
        if frame == "platform":
            return _IDENTITY.copy()
        if frame == "tcp":
            return np.array(anchors.T_platform_tcp)
        raise KinematicsError(f"frame: {frame!r}; expected 'platform', 'tcp' or a pose T_platform_frame")
    return as_xyzquat(frame)


@dataclass(frozen=True)
class FramePose:
    """FK answer for one frame.

    ``pose`` ``T_reference_frame`` (SE3); ``covariance`` (6, 6) of its local error (None when
    no length covariance was given); ``iterations`` and ``condition`` as in ``ForwardResult``.
    """

    pose: pin.SE3
    covariance: np.ndarray | None
    iterations: int
    condition: float

    @property
    def xyzquat(self) -> np.ndarray:
        """``pose`` as XYZQUAT (7,)."""
        return as_xyzquat(self.pose)


def solve_frame(
    solver: ForwardSolver,
    lengths: np.ndarray,
    frame: str | np.ndarray | pin.SE3 = "tcp",
    *,
    T_base_reference: np.ndarray | pin.SE3 | None = None,
    P_lengths: np.ndarray | None = None,
    guess: np.ndarray | pin.SE3 | None = None,
) -> FramePose:
    """Forward kinematics of strut lengths (6,) [m] answered for ``frame``.

    ``frame`` is ``"platform"``, ``"tcp"`` or a pose ``T_platform_frame`` (a pivot);
    ``T_base_reference`` the frame the answer is seen from (default the base);
    ``P_lengths`` (6, 6) [m²] a length covariance to carry to the frame. ``guess`` is a
    platform pose, as for :meth:`ForwardSolver.solve` (whose warm start this updates).
    """
    T_pf = named_frame(solver.anchors, frame)
    res = solver.solve(lengths, guess)
    pose = frame_pose(res.pose, T_pf, T_base_reference)
    cov = None
    if P_lengths is not None:
        a = solver.anchors
        J = fk_jacobian(a.base_anchors, a.platform_anchors, res.pose)
        cov = linear_tcp_covariance(J, np.asarray(P_lengths, dtype=float),
                                    tcp_adjoint(xyzquat_to_se3(T_pf)))
    return FramePose(pose, cov, res.iterations, res.condition)
