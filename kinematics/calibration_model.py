"""The kinematic parameters a geometric calibration identifies, their layout, gauge and residual models.

Parameters are corrections ``g`` (48,) to a nominal machine, laid out as the
budget's geometry-error vector (:data:`kinematics.sensitivity.PARAMETER_SLICES`)::

    g = [dL (6) | da (6x3, base frame) | db (6x3, platform frame) | dt (3, platform frame), dtheta (3)]

``dL_i`` is the strut length offset: the anchor-to-anchor length of leg ``i``
is its encoder reading plus ``dL_i`` (the meaning of
``ModelAnchors.length_offset``). The TCP offset becomes
``T_platform_tcp = (R_pt exp(dtheta), t_pt + dt)``.

Gauge. The reference instrument's frame *is* the base frame (its registration
to the base is not identified here), so the base anchors are observed in it.
The platform frame is not observed: moving it by a rigid ``G`` (``b_i -> G b_i``,
``T_platform_tcp -> G T_platform_tcp``, the platform pose by ``G^-1``) changes
neither a strut length nor a TCP pose. The six gauge freedoms are fixed by
defining the platform frame by its anchors: ``sum_i db_i = 0`` (the anchors'
centroid stays put) and ``sum_i (b_i - c) x db_i = 0`` (they do not rotate as a
whole). With full reference poses 48 - 6 = 42 parameters remain; from
positions only the TCP rotation ``dtheta`` does not enter any measurement and
is left out (39).

Two residual models, both whitened by the noise of the encoder and of the
instrument at each pose:

- **IK** (needs reference orientations): the platform pose from the measured
  TCP pose, ``T_base_platform = T_base_tcp T_platform_tcp^-1``, predicts the
  six lengths; the residual is predicted minus ``encoder + dL``. No forward
  kinematics, exact in the parameters.
- **FK**: forward kinematics of ``encoder + dL`` on the parametrised anchors
  predicts the TCP pose; the residual is its position (base frame) and, when
  measured, its local orientation error. Its Jacobian is
  :func:`kinematics.sensitivity.tcp_geometry_jacobian`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import null_space
from scipy.spatial.transform import Rotation

from kinematics.errors import GeometryError, KinematicsError
from kinematics.forward import ForwardSolver
from kinematics.inverse import strut_directions, strut_lengths
from kinematics.model_anchors import ModelAnchors
from kinematics.se3 import as_xyzquat, rt_to_xyzquat, xyzquat_to_rt, xyzquat_to_se3
from kinematics.sensitivity import N_PARAMETERS, PARAMETER_SLICES, tcp_geometry_jacobian


def _parameter_names() -> tuple[str, ...]:
    names = [f"length_offset{i}" for i in range(1, 7)]
    names += [f"base{i}_{k}" for i in range(1, 7) for k in "xyz"]
    names += [f"platform{i}_{k}" for i in range(1, 7) for k in "xyz"]
    names += ["tcp_x", "tcp_y", "tcp_z", "tcp_rx", "tcp_ry", "tcp_rz"]
    return tuple(names)


#: Names of the 48 parameters, in the order of ``g`` (legs 1..6).
PARAMETER_NAMES: tuple[str, ...] = _parameter_names()
#: Indices of the TCP rotation, which positions alone cannot see.
TCP_ROTATION = np.arange(45, 48)
_B = PARAMETER_SLICES["platform_anchors"]


@dataclass(frozen=True, eq=False)
class KinematicParameters:
    """The kinematic description a calibration identifies (an immutable value).

    Attributes
    ----------
    base_anchors, platform_anchors : ndarray, shape (6, 3)
        ``a_i`` (base frame) and ``b_i`` (platform frame) [m].
    length_offsets : ndarray, shape (6,)
        Anchor-to-anchor length minus encoder reading, per leg [m].
    T_platform_tcp : ndarray, shape (7,)
        TCP frame in the platform frame, XYZQUAT.
    """

    base_anchors: np.ndarray
    platform_anchors: np.ndarray
    length_offsets: np.ndarray
    T_platform_tcp: np.ndarray

    def __post_init__(self) -> None:
        for name, shape in (("base_anchors", (6, 3)), ("platform_anchors", (6, 3)),
                            ("length_offsets", (6,))):
            arr = np.array(getattr(self, name), dtype=float)
            if arr.shape != shape or not np.all(np.isfinite(arr)):
                raise GeometryError(f"{name}: shape {arr.shape}; expected finite {shape} in m")
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        tcp = np.array(as_xyzquat(np.asarray(self.T_platform_tcp, dtype=float)), dtype=float)
        tcp.setflags(write=False)
        object.__setattr__(self, "T_platform_tcp", tcp)

    @classmethod
    def nominal(cls, base_anchors: np.ndarray, platform_anchors: np.ndarray,
                T_platform_tcp: np.ndarray) -> KinematicParameters:
        """A nominal machine: the given anchors and TCP offset, zero length offsets."""
        return cls(base_anchors, platform_anchors, np.zeros(6), T_platform_tcp)

    def corrected(self, g: np.ndarray) -> KinematicParameters:
        """The parameters moved by a correction ``g`` (48,) laid out as :data:`PARAMETER_NAMES`."""
        g = np.asarray(g, dtype=float)
        if g.shape != (N_PARAMETERS,) or not np.all(np.isfinite(g)):
            raise KinematicsError(f"g: shape {g.shape}; expected finite ({N_PARAMETERS},)")
        R, t = xyzquat_to_rt(self.T_platform_tcp)
        R_new = R @ Rotation.from_rotvec(g[45:48]).as_matrix()
        return KinematicParameters(
            self.base_anchors + g[PARAMETER_SLICES["base_anchors"]].reshape(6, 3),
            self.platform_anchors + g[_B].reshape(6, 3),
            self.length_offsets + g[PARAMETER_SLICES["lengths"]],
            rt_to_xyzquat(R_new, t + g[42:45]),
        )

    def difference(self, other: KinematicParameters) -> np.ndarray:
        """``g`` (48,) such that ``self.corrected(g)`` is ``other`` (rotation part to first order)."""
        R0, t0 = xyzquat_to_rt(self.T_platform_tcp)
        R1, t1 = xyzquat_to_rt(other.T_platform_tcp)
        return np.concatenate([
            other.length_offsets - self.length_offsets,
            (other.base_anchors - self.base_anchors).ravel(),
            (other.platform_anchors - self.platform_anchors).ravel(),
            t1 - t0,
            Rotation.from_matrix(R0.T @ R1).as_rotvec(),
        ])

    def tcp_poses(self, platform_poses: np.ndarray) -> np.ndarray:
        """TCP poses ``(..., 7)`` of platform poses ``(..., 7)`` (``T_base_platform T_platform_tcp``)."""
        R, p = xyzquat_to_rt(platform_poses)
        R_pt, t_pt = xyzquat_to_rt(self.T_platform_tcp)
        return rt_to_xyzquat(R @ R_pt, p + R @ t_pt)

    def platform_poses(self, tcp_poses: np.ndarray) -> np.ndarray:
        """Platform poses ``(..., 7)`` of TCP poses ``(..., 7)`` (``T_base_tcp T_platform_tcp^-1``)."""
        R, p = xyzquat_to_rt(tcp_poses)
        R_pt, t_pt = xyzquat_to_rt(self.T_platform_tcp)
        R_bp = R @ R_pt.T
        return rt_to_xyzquat(R_bp, p - R_bp @ t_pt)

    def encoder_lengths(self, platform_poses: np.ndarray) -> np.ndarray:
        """What the encoders read ``(..., 6)`` [m] at platform poses ``(..., 7)`` (lengths minus offsets)."""
        return strut_lengths(self.base_anchors, self.platform_anchors, platform_poses) - self.length_offsets

    def solver(self, home: np.ndarray | None = None) -> ForwardSolver:
        """An uncompiled forward solver on these anchors, without stroke limits (a calibration tool)."""
        anchors = ModelAnchors.from_arrays(self.base_anchors, self.platform_anchors)
        return ForwardSolver(anchors, home=home, compile=False)


def _gauge_constraints(nominal: KinematicParameters) -> np.ndarray:
    b = nominal.platform_anchors - nominal.platform_anchors.mean(axis=0)
    C = np.zeros((6, N_PARAMETERS))
    for i in range(6):
        cols = slice(_B.start + 3 * i, _B.start + 3 * i + 3)
        C[:3, cols] = np.eye(3)
        C[3:, cols] = _skew(b[i])
    return C


def _skew(w: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def gauge_aligned(nominal: KinematicParameters, g: np.ndarray) -> np.ndarray:
    """The correction ``g`` (48,) moved along the gauge so that it meets the gauge constraints.

    Any machine's description can be re-expressed in the platform frame of
    the gauge by a rigid change ``(v, w)`` of its platform frame (first order:
    ``db_i -= v + w x b_i``, ``dt -= v + w x t``, ``dtheta -= R_pt^T w``); this
    is how a true machine is compared with a calibrated one.
    """
    R_pt, t = xyzquat_to_rt(nominal.T_platform_tcp)
    G = np.zeros((N_PARAMETERS, 6))
    for i, b in enumerate(nominal.platform_anchors):
        rows = slice(_B.start + 3 * i, _B.start + 3 * i + 3)
        G[rows, :3] = np.eye(3)
        G[rows, 3:] = -_skew(b)
    G[42:45, :3] = np.eye(3)
    G[42:45, 3:] = -_skew(t)
    G[45:48, 3:] = R_pt.T
    C = _gauge_constraints(nominal)
    g = np.asarray(g, dtype=float)
    return g - G @ np.linalg.solve(C @ G, C @ g)


def gauge_basis(nominal: KinematicParameters, free: np.ndarray) -> np.ndarray:
    """Basis ``(n_free, n_free - 6)`` of the free corrections that respect the platform-frame gauge.

    ``free`` is a boolean mask (48,). Columns are unit vectors for every free
    parameter but the platform anchors, whose 18 corrections are spanned by
    the 12-dimensional null space of the six gauge constraints (see the module
    docstring), so units are never mixed within a column.
    """
    free = np.asarray(free, dtype=bool)
    C = _gauge_constraints(nominal)[:, _B]
    if not free[_B].all():
        raise KinematicsError("free: the platform anchors must all be free (the gauge is fixed on them)")
    index = np.flatnonzero(free)
    columns = []
    b_null = null_space(C)
    for j, k in enumerate(index):
        if _B.start <= k < _B.stop:
            continue
        e = np.zeros(index.size)
        e[j] = 1.0
        columns.append(e)
    for col in b_null.T:
        e = np.zeros(index.size)
        e[(index >= _B.start) & (index < _B.stop)] = col
        columns.append(e)
    return np.stack(columns, axis=1)


def ik_residual(params: KinematicParameters, tcp_poses: np.ndarray, encoders: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """IK residual, its Jacobian and its sensitivity to the measured pose.

    Returns ``r`` (N, 6) [m] = predicted anchor distances at the measured TCP
    poses ``(N, 7)`` minus ``encoders (N, 6) + dL``; ``J_r_g`` (N, 6, 48); and
    ``J_r_meas`` (N, 6, 6), the derivative with respect to a measured-pose
    error ``[dp (base frame), dphi (local TCP rotation)]`` (for the noise model).
    """
    platform = params.platform_poses(tcp_poses)
    R_bt, _ = xyzquat_to_rt(tcp_poses)
    R_pt, t_pt = xyzquat_to_rt(params.T_platform_tcp)
    R_bp, _ = xyzquat_to_rt(platform)
    u = strut_directions(params.base_anchors, params.platform_anchors, platform)
    predicted = strut_lengths(params.base_anchors, params.platform_anchors, platform)
    r = predicted - encoders - params.length_offsets
    v = np.einsum("nkj,nik->nij", R_bp, u)          # R_bp^T u_i, platform frame
    v_tcp = np.einsum("nkj,nik->nij", R_bt, u)      # R_bt^T u_i, TCP frame
    w = (params.platform_anchors - t_pt) @ R_pt     # R_pt^T (b_i - t), TCP frame
    n = r.shape[0]
    J = np.zeros((n, 6, N_PARAMETERS))
    legs = np.arange(6)
    J[:, legs, legs] = -1.0
    for i in range(6):
        J[:, i, 6 + 3 * i:9 + 3 * i] = -u[:, i]
        J[:, i, 24 + 3 * i:27 + 3 * i] = v[:, i]
    J[:, :, 42:45] = -v
    J[:, :, 45:48] = np.cross(v_tcp, w[None])
    J_meas = np.concatenate([u, -np.cross(v_tcp, w[None])], axis=-1)
    return r, J, J_meas


def fk_jacobians(params: KinematicParameters, platform_poses: np.ndarray, *, positions_only: bool
                 ) -> tuple[np.ndarray, np.ndarray]:
    """FK-residual Jacobians at platform poses ``(N, 7)``: ``J_r_g`` (N, k, 48), ``J_r_lengths`` (N, k, 6).

    Rows are the TCP position (base frame) and, unless ``positions_only``, the
    local TCP rotation (k = 3 or 6); the lengths are those the encoders read plus ``dL``.
    """
    tcp = params.tcp_poses(platform_poses)
    R_t, _ = xyzquat_to_rt(tcp)
    J_local = tcp_geometry_jacobian(params.base_anchors, params.platform_anchors, platform_poses,
                                    xyzquat_to_se3(params.T_platform_tcp))
    J = np.einsum("nij,njk->nik", R_t, J_local[:, :3])
    if not positions_only:
        J = np.concatenate([J, J_local[:, 3:]], axis=1)
    return J, J[..., :6]


def forward_poses(params: KinematicParameters, encoders: np.ndarray, guess: np.ndarray | None
                  ) -> np.ndarray:
    """Platform poses ``(N, 7)`` of encoder readings ``(N, 6)`` [m] plus ``dL`` (FK from ``guess`` (N, 7)).

    Without a guess every row starts from the solver's mid-stroke pose. Raises
    ``KinematicsError`` naming the first pose (1-based) whose forward kinematics fails.
    """
    lengths = np.asarray(encoders, dtype=float) + params.length_offsets
    solver = params.solver(None if guess is None else guess[0])
    fk = solver.solve_batch(lengths, guess=guess, check_jump=False)
    if not fk.ok.all():
        row = int(np.flatnonzero(~fk.ok)[0])
        raise KinematicsError(f"pose {row + 1}: forward kinematics failed (status {int(fk.status[row])})")
    return fk.poses


def fk_residual(params: KinematicParameters, reference: np.ndarray, encoders: np.ndarray,
                guess: np.ndarray | None) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """FK residual, its Jacobian, its sensitivity to the encoder readings and the solved platform poses.

    ``reference`` is ``(N, 3)`` TCP positions or ``(N, 7)`` TCP poses. Returns
    ``r`` (N, k) = ``[p_pred - p_ref (base frame) [m], log(R_ref^T R_pred) [rad]]``
    (k = 3 or 6), ``J_r_g`` (N, k, 48), ``J_r_lengths`` (N, k, 6) and the
    platform poses ``(N, 7)`` (:func:`forward_poses`).
    """
    ref = np.asarray(reference, dtype=float)
    positions_only = ref.shape[-1] == 3
    platform = forward_poses(params, encoders, guess)
    R_t, p_t = xyzquat_to_rt(params.tcp_poses(platform))
    r = p_t - ref[:, :3]
    if not positions_only:
        R_ref, _ = xyzquat_to_rt(ref)
        rot = Rotation.from_matrix(np.einsum("nji,njk->nik", R_ref, R_t)).as_rotvec()
        r = np.concatenate([r, rot], axis=1)
    J, J_L = fk_jacobians(params, platform, positions_only=positions_only)
    return r, J, J_L, platform


def whitening(J_noise: np.ndarray, noise_cov: np.ndarray, direct_var: np.ndarray) -> np.ndarray:
    """Inverse Cholesky factors ``(N, k, k)`` of ``diag(direct_var) + J_noise noise_cov J_noise^T``.

    ``J_noise`` (N, k, m) maps an ``m``-long noise of covariance ``noise_cov``
    (N, m, m) onto the residual; ``direct_var`` (N, k) is noise added to the
    residual itself.
    """
    W = np.einsum("nij,njk,nlk->nil", J_noise, noise_cov, J_noise)
    W[:, np.arange(W.shape[1]), np.arange(W.shape[1])] += direct_var
    try:
        L = np.linalg.cholesky(W)
    except np.linalg.LinAlgError as exc:
        raise KinematicsError("noise covariance of the residual is not positive definite; "
                              "give a non-zero instrument or encoder noise") from exc
    return np.linalg.inv(L)


__all__ = [
    "PARAMETER_NAMES",
    "TCP_ROTATION",
    "KinematicParameters",
    "fk_jacobians",
    "fk_residual",
    "forward_poses",
    "gauge_aligned",
    "gauge_basis",
    "ik_residual",
    "whitening",
]
