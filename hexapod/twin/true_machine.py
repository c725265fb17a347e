"""A "true" machine around a nominal one: what the twin builds when its geometry is not the drawing's."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from hexapod.geometry import HexapodGeometry
from kinematics import rt_to_xyzquat, xyzquat_to_rt


@dataclass(frozen=True, eq=False)
class TrueMachine:
    """The real geometry and the encoders' length offsets (anchor length minus encoder reading) [m]."""

    geometry: HexapodGeometry
    length_offsets: np.ndarray


def random_true_machine(
    nominal: HexapodGeometry,
    rng: np.random.Generator,
    *,
    anchor_error_m: tuple[float, float] = (10e-6, 50e-6),
    length_offset_std_m: float = 50e-6,
    tcp_error_m: float = 50e-6,
    tcp_rotation_rad: float = 50e-6,
) -> TrueMachine:
    """Draw a true machine: each anchor moved by a random direction times a size in ``anchor_error_m``.

    Length offsets and the TCP offset translation are normal with the given
    stds; the TCP frame is turned by a normal rotation vector. Seeded by ``rng``.
    """
    lo, hi = anchor_error_m

    def shifts() -> np.ndarray:
        d = rng.standard_normal((6, 3))
        return d / np.linalg.norm(d, axis=1, keepdims=True) * rng.uniform(lo, hi, (6, 1))

    R, t = xyzquat_to_rt(nominal.tcp_offset)
    R_true = R @ Rotation.from_rotvec(tcp_rotation_rad * rng.standard_normal(3)).as_matrix()
    geometry = HexapodGeometry.from_arrays(
        nominal.base_anchors + shifts(), nominal.platform_anchors + shifts(),
        stroke=(nominal.length_min, nominal.length_max), home_pose=nominal.home_pose,
        base_cone=nominal.base_cone_rad, platform_cone=nominal.platform_cone_rad,
        tcp_offset=rt_to_xyzquat(R_true, t + tcp_error_m * rng.standard_normal(3)),
    )
    return TrueMachine(geometry, length_offset_std_m * rng.standard_normal(6))


__all__ = ["TrueMachine", "random_true_machine"]
