"""GUM linear accuracy budget at one or many poses: TCP pose std per source, combined, variance shares.

For source ``s`` with factor ``S_s`` (:mod:`hexapod.budget.sources`) and the
TCP geometry Jacobian ``J = dxi_tcp/dg`` (:mod:`kinematics.sensitivity`), the
contribution is ``Sigma_s = (J S_s)(J S_s)^T`` on the local TCP tangent
``[v, w]``; independent sources add, ``Sigma = sum_s Sigma_s`` (GUM law of
propagation of uncertainty, first order). Position and orientation figures are
the root of the trace of the 3x3 blocks (the RMS radial error), so shares of
variance add up to one.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from estimation.errors import ConfigError
from hexapod.budget.sources import ErrorSource
from hexapod.joint_layout import joint_groups
from kinematics.inverse import strut_lengths
from kinematics.sensitivity import N_PARAMETERS, PARAMETER_SLICES, tcp_geometry_jacobian

if TYPE_CHECKING:
    from hexapod.geometry import HexapodGeometry


def reference_lengths_of(geometry: HexapodGeometry) -> np.ndarray:
    """Strut lengths ``(6,)`` [m] where the encoders are zeroed: the retracted end of the stroke."""
    return np.full(6, geometry.length_min)


def tcp_jacobian(geometry: HexapodGeometry, poses: np.ndarray) -> np.ndarray:
    """``dxi_tcp/dg`` ``(..., 6, 48)`` of ``geometry`` at platform poses ``(..., 7)``."""
    return tcp_geometry_jacobian(
        geometry.base_anchors, geometry.platform_anchors, poses, geometry.T_platform_tcp
    )


def source_factors(
    geometry: HexapodGeometry, sources: Sequence[ErrorSource], poses: np.ndarray
) -> list[np.ndarray]:
    """Factors ``S_s`` ``(..., 48, k_s)`` of every source at platform poses ``(..., 7)``.

    A joint shared by two legs (6-3, 3-3 layouts) is one physical point: both legs get
    the error drawn for the first of them (:func:`shared_joint_map`).
    """
    lengths = strut_lengths(geometry.base_anchors, geometry.platform_anchors, poses)
    reference = reference_lengths_of(geometry)
    M = shared_joint_map(geometry)
    return [s.factor(lengths, reference) if M is None else M @ s.factor(lengths, reference)
            for s in sources]


def shared_joint_map(geometry: HexapodGeometry) -> np.ndarray | None:
    """``(48, 48)`` map copying each shared joint's anchor error to its second leg (None: none shared)."""
    M, shared = np.eye(N_PARAMETERS), False
    for name in ("base_anchors", "platform_anchors"):
        start = PARAMETER_SLICES[name].start
        for group in joint_groups(getattr(geometry, name), geometry.length_scale):
            for j in group[1:]:
                rows, first = start + 3 * j + np.arange(3), start + 3 * group[0] + np.arange(3)
                M[rows] = 0.0
                M[rows, first] = 1.0
                shared = True
    return M if shared else None


def _check_sources(sources: Sequence[ErrorSource]) -> None:
    if not sources:
        raise ConfigError("sources: empty; expected at least one error source")
    names = [s.name for s in sources]
    if len(set(names)) != len(names):
        raise ConfigError(f"sources: repeated names {names}; expected each source once")


@dataclass(frozen=True, eq=False)
class StaticBudget:
    """Per-source and combined TCP pose covariances at a batch of poses.

    Attributes
    ----------
    names : tuple of str
        Source names, in order.
    poses : ndarray, shape (..., 7)
        Platform poses ``T_base_platform`` (XYZQUAT).
    covariances : ndarray, shape (..., S, 6, 6)
        Contribution of each source to the local TCP pose covariance [m^2, rad^2].
    """

    names: tuple[str, ...]
    poses: np.ndarray
    covariances: np.ndarray

    @property
    def combined(self) -> np.ndarray:
        """Combined covariance ``(..., 6, 6)``."""
        return self.covariances.sum(axis=-3)

    @property
    def std(self) -> np.ndarray:
        """Per-source standard deviations ``(..., S, 6)`` of ``[vx, vy, vz, wx, wy, wz]`` [m, rad]."""
        return np.sqrt(np.diagonal(self.covariances, axis1=-2, axis2=-1))

    @property
    def combined_std(self) -> np.ndarray:
        """Combined standard deviations ``(..., 6)`` [m, rad]."""
        return np.sqrt(np.diagonal(self.combined, axis1=-2, axis2=-1))

    @property
    def position_std(self) -> np.ndarray:
        """Per-source RMS radial position error ``(..., S)`` [m]."""
        return np.sqrt(np.trace(self.covariances[..., :3, :3], axis1=-2, axis2=-1))

    @property
    def orientation_std(self) -> np.ndarray:
        """Per-source RMS orientation error ``(..., S)`` [rad]."""
        return np.sqrt(np.trace(self.covariances[..., 3:, 3:], axis1=-2, axis2=-1))

    @property
    def combined_position_std(self) -> np.ndarray:
        """Combined RMS radial position error ``(...,)`` [m]."""
        return np.sqrt(np.sum(self.position_std**2, axis=-1))

    @property
    def combined_orientation_std(self) -> np.ndarray:
        """Combined RMS orientation error ``(...,)`` [rad]."""
        return np.sqrt(np.sum(self.orientation_std**2, axis=-1))

    @property
    def position_share(self) -> np.ndarray:
        """Share of the position variance per source ``(..., S)``, summing to 1."""
        var = self.position_std**2
        return var / np.maximum(var.sum(axis=-1, keepdims=True), np.finfo(float).tiny)

    @property
    def orientation_share(self) -> np.ndarray:
        """Share of the orientation variance per source ``(..., S)``, summing to 1."""
        var = self.orientation_std**2
        return var / np.maximum(var.sum(axis=-1, keepdims=True), np.finfo(float).tiny)

    @property
    def dominant(self) -> np.ndarray:
        """Index ``(...,)`` of the source with the largest position share."""
        return np.argmax(self.position_share, axis=-1)

    def table(self, index: tuple[int, ...] = ()) -> list[dict[str, float | str]]:
        """Rows (one per source, then ``combined``) at pose ``index``, in µm and µrad."""
        std, pos, ori = self.std[index], self.position_std[index], self.orientation_std[index]
        p_share, o_share = self.position_share[index], self.orientation_share[index]
        rows: list[dict[str, float | str]] = []
        keys = ("x_um", "y_um", "z_um", "rx_urad", "ry_urad", "rz_urad")
        for k, name in enumerate(self.names):
            row: dict[str, float | str] = {"source": name}
            row.update({key: 1e6 * float(v) for key, v in zip(keys, std[k], strict=True)})
            row.update(position_um=1e6 * float(pos[k]), orientation_urad=1e6 * float(ori[k]),
                       position_share=float(p_share[k]), orientation_share=float(o_share[k]))
            rows.append(row)
        total: dict[str, float | str] = {"source": "combined"}
        total.update({key: 1e6 * float(v) for key, v in zip(keys, self.combined_std[index], strict=True)})
        total.update(position_um=1e6 * float(self.combined_position_std[index]),
                     orientation_urad=1e6 * float(self.combined_orientation_std[index]),
                     position_share=1.0, orientation_share=1.0)
        rows.append(total)
        return rows


def static_budget(
    geometry: HexapodGeometry,
    sources: Sequence[ErrorSource],
    poses: np.ndarray | None = None,
) -> StaticBudget:
    """Linear (GUM) TCP budget of ``sources`` at platform poses ``(..., 7)`` (default: home).

    Raises ``KinematicsError`` at a singular pose and ``ConfigError`` for an
    empty or repeated source list.
    """
    _check_sources(sources)
    poses = np.asarray(geometry.home_pose if poses is None else poses, dtype=float)
    J = tcp_jacobian(geometry, poses)
    covs = []
    for S in source_factors(geometry, sources, poses):
        A = J @ S
        covs.append(A @ np.swapaxes(A, -1, -2))
    return StaticBudget(tuple(s.name for s in sources), poses, np.stack(covs, axis=-3))
