"""FK along a trajectory: each row warm-started from the last, in one compiled scan.

:meth:`kinematics.forward.ForwardSolver.solve_batch` solves rows independently
from one guess (a threaded map: any order, any rows). Rows of a recording
follow each other: from the previous row's solution two Newton steps reach
the residual tolerance, and the inverse IK Jacobian ``J⁻¹`` (what rates need:
``[v, ω] = J⁻¹ L̇``) comes from the last iterate's Jacobian at little cost.
:func:`track_function` is that step as a CasADi function in the layout of
:class:`kinematics.compiled_scan.CompiledScan`; :func:`track` runs it, the full
solver taking any row where the two steps do not converge.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from kinematics.compiled_scan import CompiledScan
from kinematics.errors import KinematicsError
from kinematics.forward_codegen import (
    anchor_digest,
    householder_inverse,
    newton_iterations,
    pose_jump,
)
from kinematics.model_anchors import ModelAnchors

#: Newton steps per row (from the previous row's pose).
TRACK_NEWTON_STEPS = 2

#: Layout: u = [pose (7), L (6), limits (3): residual tol, max jump (length, rad)];
#: y = [pose (7), J⁻¹ (36, row-major), ok (1)].
_N_IN, _N_OUT = 16, 44


def track_function(anchors: ModelAnchors) -> ca.Function:
    """One row of :func:`track` for ``anchors`` as a CasADi SX function ``(u) -> (y)``."""
    u = ca.SX.sym("u", _N_IN)
    pose, L, limits = u[0:7], u[7:13], u[13:16]
    x, res, J_scaled = newton_iterations(pose, L, anchors, TRACK_NEWTON_STEPS)
    J_inv_scaled = householder_inverse(J_scaled)
    # J = J_scaled · diag(1, 1, 1, ℓ, ℓ, ℓ): J⁻¹'s rotation rows are /ℓ
    J_inv = ca.vertcat(J_inv_scaled[0:3, :], J_inv_scaled[3:6, :] / anchors.length_scale)
    jump = pose_jump(pose, x)
    ok = ca.logic_and(ca.logic_and(res[-1] <= limits[0], jump[0] <= limits[1]),
                      jump[1] <= limits[2])
    return ca.Function(f"hexfk_track_{TRACK_NEWTON_STEPS}_{anchor_digest(anchors)}", [u],
                       [ca.vertcat(x, ca.reshape(J_inv.T, 36, 1), ok)])


def track(solver: object, lengths: np.ndarray, start: np.ndarray
          ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Poses ``(N, 7)``, ``J⁻¹`` ``(N, 6, 6)`` and ``ok`` ``(N,)`` of consecutive ``lengths`` ``(N, 6)``.

    ``solver`` is the :class:`kinematics.forward.ForwardSolver` (its anchors,
    tolerances and full solver); the first row starts from ``start`` (7,).
    Rows no start converges from are NaN with ``ok`` False; the next row
    starts from the last good pose.
    """
    from kinematics.differential import fk_jacobian

    L = np.ascontiguousarray(lengths, dtype=float)
    n = len(L)
    poses, J_inv = np.full((n, 7), np.nan), np.full((n, 6, 6), np.nan)
    ok = np.zeros(n, dtype=bool)
    scan = solver._track_scan()  # type: ignore[attr-defined]
    u, y = np.zeros(_N_IN), np.zeros(_N_OUT)
    u[13] = solver.residual_tol  # type: ignore[attr-defined]
    u[14:16] = solver.max_jump  # type: ignore[attr-defined]
    out = np.empty((n, 43))
    last = np.asarray(start, dtype=float)
    k = 0
    while k < n:
        taken = 0
        if scan is not None:
            u[:7] = last
            taken = scan(u, y, L[k:], out[k:])
            if taken:
                poses[k:k + taken] = out[k:k + taken, :7]
                J_inv[k:k + taken] = out[k:k + taken, 7:].reshape(taken, 6, 6)
                ok[k:k + taken] = True
                last = poses[k + taken - 1]
                k += taken
                continue
        try:  # the full solver takes the row the scan declined
            result = solver.solve(L[k], guess=last)  # type: ignore[attr-defined]
        except KinematicsError:
            pass
        else:
            from kinematics.se3 import se3_to_xyzquat

            last = poses[k] = se3_to_xyzquat(result.pose)
            J_inv[k] = fk_jacobian(solver.anchors.base_anchors,  # type: ignore[attr-defined]
                                   solver.anchors.platform_anchors, poses[k])  # type: ignore[attr-defined]
            ok[k] = True
        k += 1
    return poses, J_inv, ok


def track_scan(anchors: ModelAnchors, compile: bool = True) -> CompiledScan | None:
    """The compiled scan of :func:`track_function`, or None (no compiler, or not wanted)."""
    if not compile:
        return None
    scan = CompiledScan(track_function(anchors), n_state=7, seq_offset=7, n_seq=6,
                        ok_index=_N_OUT - 1, keep=np.arange(43))
    return scan if scan.available else None


__all__ = ["TRACK_NEWTON_STEPS", "track", "track_function", "track_scan"]
