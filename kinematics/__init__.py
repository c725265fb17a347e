"""Geometry maths of a six-strut hexapod (6-6, 6-3, 3-3): IK, FK, frames, Jacobians, covariance.

This package takes anchor arrays or a ``pinocchio.Model``; it never imports
``hexapod``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from estimation._infra.lazy import lazy_attributes

if TYPE_CHECKING:
    from kinematics.assembly import (
        AssemblyModes,
        solve_all,
    )
    from kinematics.covariance import (
        K_AXIS_95,
        K_JOINT_95,
        LinearLawValidation,
        PoseCovariance,
        linear_tcp_covariance,
        propagate_pose_covariance,
        region_scale,
        validate_linear_law,
    )
    from kinematics.differential import (
        dimensionless_jacobian,
        fk_jacobian,
        singularity_measures,
    )
    from kinematics.errors import (
        GeometryError,
        KinematicsError,
    )
    from kinematics.euler import from_euler, to_euler
    from kinematics.forward import (
        BatchResult,
        FKStatus,
        ForwardResult,
        ForwardSolver,
    )
    from kinematics.frames import FramePose, frame_covariance, frame_pose, solve_frame
    from kinematics.inverse import (
        StrutLimits,
        check_reachable,
        ik_jacobian,
        joint_cone_angles,
        leg_frame_rotations,
        reachable_mask,
        strut_directions,
        strut_lengths,
        strut_vectors,
        universal_joint_angles,
    )
    from kinematics.model_anchors import (
        ModelAnchors,
        anchor_length_scale,
        minimal_model,
        read_model_anchors,
    )
    from kinematics.se3 import (
        as_xyzquat,
        matrix_to_quaternion,
        quaternion_to_matrix,
        rt_to_xyzquat,
        se3_to_xyzquat,
        xyzquat_to_rt,
        xyzquat_to_se3,
    )
    from kinematics.sensitivity import (
        pose_base_anchor_jacobian,
        pose_platform_anchor_jacobian,
        tcp_adjoint,
        tcp_geometry_jacobian,
        tcp_offset_jacobian,
    )
    from kinematics.strut_motion import (
        GRAVITY_BASE,
        anchor_motion,
        anchor_skews,
        axial_specific_force,
        coupling_from_lengths,
        coupling_from_rates,
        coupling_from_twist_inputs,
        strut_rates,
        transverse_specific_force,
    )
# Importing the package stays cheap (the command line's --help must not load the
# whole numerical stack): each name is imported from its module on first use.
_EXPORTS: dict[str, str] = {
    "AssemblyModes": "kinematics.assembly",
    "solve_all": "kinematics.assembly",
    "K_AXIS_95": "kinematics.covariance",
    "K_JOINT_95": "kinematics.covariance",
    "LinearLawValidation": "kinematics.covariance",
    "PoseCovariance": "kinematics.covariance",
    "linear_tcp_covariance": "kinematics.covariance",
    "propagate_pose_covariance": "kinematics.covariance",
    "region_scale": "kinematics.covariance",
    "validate_linear_law": "kinematics.covariance",
    "fk_jacobian": "kinematics.differential",
    "singularity_measures": "kinematics.differential",
    "GeometryError": "kinematics.errors",
    "KinematicsError": "kinematics.errors",
    "BatchResult": "kinematics.forward",
    "FKStatus": "kinematics.forward",
    "ForwardResult": "kinematics.forward",
    "ForwardSolver": "kinematics.forward",
    "StrutLimits": "kinematics.inverse",
    "check_reachable": "kinematics.inverse",
    "ik_jacobian": "kinematics.inverse",
    "joint_cone_angles": "kinematics.inverse",
    "leg_frame_rotations": "kinematics.inverse",
    "reachable_mask": "kinematics.inverse",
    "strut_directions": "kinematics.inverse",
    "strut_lengths": "kinematics.inverse",
    "strut_vectors": "kinematics.inverse",
    "universal_joint_angles": "kinematics.inverse",
    "ModelAnchors": "kinematics.model_anchors",
    "minimal_model": "kinematics.model_anchors",
    "read_model_anchors": "kinematics.model_anchors",
    "as_xyzquat": "kinematics.se3",
    "matrix_to_quaternion": "kinematics.se3",
    "quaternion_to_matrix": "kinematics.se3",
    "rt_to_xyzquat": "kinematics.se3",
    "se3_to_xyzquat": "kinematics.se3",
    "xyzquat_to_rt": "kinematics.se3",
    "xyzquat_to_se3": "kinematics.se3",
    "pose_base_anchor_jacobian": "kinematics.sensitivity",
    "pose_platform_anchor_jacobian": "kinematics.sensitivity",
    "tcp_adjoint": "kinematics.sensitivity",
    "tcp_geometry_jacobian": "kinematics.sensitivity",
    "tcp_offset_jacobian": "kinematics.sensitivity",
    "GRAVITY_BASE": "kinematics.strut_motion",
    "anchor_motion": "kinematics.strut_motion",
    "anchor_skews": "kinematics.strut_motion",
    "axial_specific_force": "kinematics.strut_motion",
    "coupling_from_lengths": "kinematics.strut_motion",
    "coupling_from_rates": "kinematics.strut_motion",
    "coupling_from_twist_inputs": "kinematics.strut_motion",
    "strut_rates": "kinematics.strut_motion",
    "transverse_specific_force": "kinematics.strut_motion",
    "dimensionless_jacobian": "kinematics.differential",
    "from_euler": "kinematics.euler",
    "to_euler": "kinematics.euler",
    "FramePose": "kinematics.frames",
    "frame_covariance": "kinematics.frames",
    "frame_pose": "kinematics.frames",
    "solve_frame": "kinematics.frames",
    "anchor_length_scale": "kinematics.model_anchors",
}

__all__ = [
    "GRAVITY_BASE",
    "K_AXIS_95",
    "K_JOINT_95",
    "AssemblyModes",
    "BatchResult",
    "FKStatus",
    "ForwardResult",
    "ForwardSolver",
    "FramePose",
    "GeometryError",
    "KinematicsError",
    "LinearLawValidation",
    "ModelAnchors",
    "PoseCovariance",
    "StrutLimits",
    "anchor_length_scale",
    "anchor_motion",
    "anchor_skews",
    "as_xyzquat",
    "axial_specific_force",
    "check_reachable",
    "coupling_from_lengths",
    "coupling_from_rates",
    "coupling_from_twist_inputs",
    "dimensionless_jacobian",
    "fk_jacobian",
    "frame_covariance",
    "frame_pose",
    "from_euler",
    "ik_jacobian",
    "joint_cone_angles",
    "leg_frame_rotations",
    "linear_tcp_covariance",
    "matrix_to_quaternion",
    "minimal_model",
    "pose_base_anchor_jacobian",
    "pose_platform_anchor_jacobian",
    "propagate_pose_covariance",
    "quaternion_to_matrix",
    "reachable_mask",
    "read_model_anchors",
    "region_scale",
    "rt_to_xyzquat",
    "se3_to_xyzquat",
    "singularity_measures",
    "solve_all",
    "solve_frame",
    "strut_directions",
    "strut_lengths",
    "strut_rates",
    "strut_vectors",
    "tcp_adjoint",
    "tcp_geometry_jacobian",
    "tcp_offset_jacobian",
    "to_euler",
    "transverse_specific_force",
    "universal_joint_angles",
    "validate_linear_law",
    "xyzquat_to_rt",
    "xyzquat_to_se3",
]


__getattr__, __dir__ = lazy_attributes(__name__, _EXPORTS, __all__)
