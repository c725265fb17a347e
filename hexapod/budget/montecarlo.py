"""Monte Carlo validation of the linear budget on the same model (JCGM 101 style).

Each sample draws every source's unit variables from its own distribution,
builds the geometry error ``g = sum_s S_s z_s`` and solves the *nonlinear*
forward kinematics of the perturbed machine (anchors ``a + da``, ``b + db``,
lengths ``L + dL``) by Newton's method from the linear prediction; the TCP
error is ``xi = log6(T_nominal^-1 T_true)``. The standard deviations of the
samples are compared with the linear ones; per JCGM 101 §8 the numerical
tolerance ``delta`` is half a unit in the last of ``n_digits`` significant
digits of the linear standard uncertainty, and ``agree`` is
``|s_MC - s_lin| <= max(delta, rel_tol * s_lin)``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from scipy.sparse import csr_array
from scipy.spatial.transform import Rotation

from estimation.errors import ConfigError
from hexapod.budget.sources import DISTRIBUTIONS, ErrorSource, draw_unit
from hexapod.budget.static import source_factors, static_budget
from kinematics.covariance import numerical_tolerance
from kinematics.differential import singularity_measures
from kinematics.errors import KinematicsError
from kinematics.forward import MAX_JUMP
from kinematics.inverse import ik_jacobian, strut_lengths
from kinematics.model_anchors import anchor_length_scale
from kinematics.se3 import xyzquat_to_rt
from kinematics.sensitivity import PARAMETER_SLICES, tcp_geometry_jacobian

if TYPE_CHECKING:
    from hexapod.geometry import HexapodGeometry

#: Newton stops when every strut residual is below this [m].
NEWTON_TOLERANCE_M = 1e-13
NEWTON_MAX_ITERATIONS = 8
#: Chord (fixed-Jacobian) steps tried first where the nominal IK Jacobian is this well conditioned.
CHORD_STEPS = 3
CHORD_MAX_CONDITION = 100.0


def sample_geometry_errors(
    geometry: HexapodGeometry,
    sources: Sequence[ErrorSource],
    pose: np.ndarray,
    n_samples: int,
    rng: np.random.Generator,
) -> np.ndarray:
    """Draws ``(n_samples, 48)`` of the geometry-error vector at one platform pose ``(7,)``."""
    factors = source_factors(geometry, sources, pose)
    g = np.zeros((48, n_samples))
    # One draw per distribution; the factors are mostly diagonal, so a sparse product is cheap.
    for distribution in DISTRIBUTIONS:
        group = [S for s, S in zip(sources, factors, strict=True) if s.distribution == distribution]
        if group:
            S = csr_array(np.concatenate(group, axis=-1))
            g += S @ draw_unit(distribution, rng, (S.shape[-1], n_samples))
    return g.T


def _log3(R: np.ndarray) -> np.ndarray:
    # Rotation vectors of (n, 3, 3) rotations: the skew part gives sin(theta) and the axis,
    # exact and fast away from theta = pi; scipy handles the few rotations near pi.
    v = 0.5 * np.stack([R[:, 2, 1] - R[:, 1, 2], R[:, 0, 2] - R[:, 2, 0], R[:, 1, 0] - R[:, 0, 1]], axis=-1)
    s = np.sqrt(np.einsum("ni,ni->n", v, v))
    c = 0.5 * (R[:, 0, 0] + R[:, 1, 1] + R[:, 2, 2] - 1.0)
    theta = np.arctan2(s, c)
    factor = np.where(s > 1e-8, theta / np.where(s > 1e-8, s, 1.0), 1.0 + s * s / 6)
    w = factor[:, None] * v
    far = c < 0.0  # theta > 90 deg
    if np.any(far):
        w[far] = Rotation.from_matrix(R[far]).as_rotvec()
    return w


def _log6_rt(R: np.ndarray, p: np.ndarray) -> np.ndarray:
    # Batched SE(3) log; kinematics.se3 has no vectorised log and pin.log6 takes one SE3 at a time.
    w = _log3(R)
    theta = np.linalg.norm(w, axis=-1)
    small = theta < 1e-4
    safe = np.where(small, 1.0, theta)
    coeff = np.where(small, 1 / 12 + theta**2 / 720,
                     (1 - safe / 2 / np.tan(safe / 2)) / safe**2)
    wxp = np.cross(w, p)
    v = p - 0.5 * wxp + coeff[:, None] * np.cross(w, wxp)
    return np.concatenate([v, w], axis=-1)


def perturbed_tcp_errors(
    geometry: HexapodGeometry, pose: np.ndarray, g: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """True local TCP errors ``(n, 6)`` of machines perturbed by ``g`` ``(n, 48)`` at platform pose ``(7,)``.

    The measured lengths are the nominal IK lengths at ``pose``; the true
    lengths are those plus ``g[:, :6]``. Also returns the mask ``(n,)`` of
    samples whose Newton solve converged; the others (a perturbed machine at or
    across a singularity) carry meaningless errors.
    """
    a0, b0 = geometry.base_anchors, geometry.platform_anchors
    n = g.shape[0]
    a = a0 + g[:, PARAMETER_SLICES["base_anchors"]].reshape(n, 6, 3)
    b = b0 + g[:, PARAMETER_SLICES["platform_anchors"]].reshape(n, 6, 3)
    lengths = strut_lengths(a0, b0, pose) + g[:, PARAMETER_SLICES["lengths"]]
    R0, p0 = xyzquat_to_rt(pose)
    # Start at the linear prediction so two Newton steps reach round-off.
    # Stacked 3x3 products use matmul (fast small-matrix loop); 2-D products with a tiny
    # matrix use einsum, as threaded BLAS costs more than the arithmetic on a busy machine.
    J_platform = tcp_geometry_jacobian(a0, b0, pose)[:, :42]
    xi = np.einsum("nk,jk->nj", g[:, :42], J_platform)
    R = R0 @ Rotation.from_rotvec(xi[:, 3:]).as_matrix()
    p = p0 + np.einsum("ij,nj->ni", R0, xi[:, :3])
    R_guess, p_guess = R, p
    # Chord steps with the nominal Jacobian contract by ~|dJ| |J^-1| ~ 1e-5 per step for
    # µm-level errors, far cheaper than a batched solve; full Newton takes over otherwise.
    J0 = ik_jacobian(a0, b0, pose)
    chord = np.linalg.inv(J0).T if np.linalg.cond(J0) < CHORD_MAX_CONDITION else None
    for iteration in range(NEWTON_MAX_ITERATIONS + 1):
        s = p[:, None, :] + b @ np.swapaxes(R, -1, -2) - a
        norm = np.sqrt(np.einsum("nij,nij->ni", s, s))
        residual = norm - lengths
        active = ~(np.max(np.abs(residual), axis=-1) < NEWTON_TOLERANCE_M)
        if not np.any(active) or iteration == NEWTON_MAX_ITERATIONS:
            break
        step = np.zeros((n, 6))
        if chord is not None and iteration < CHORD_STEPS:
            step[active] = -np.einsum("ni,ij->nj", residual[active], chord)
        else:
            idx = np.flatnonzero(active)
            # ik_jacobian checks for one (6, 3) anchor set; here each sample has its own anchors.
            u_local = (s[idx] / norm[idx, :, None]) @ R[idx]
            J = np.concatenate([u_local, np.cross(b[idx], u_local)], axis=-1)
            try:
                step[idx] = np.linalg.solve(J, -residual[idx, :, None])[..., 0]
            except np.linalg.LinAlgError:
                # A sample exactly at a singularity is left unsolved rather than stop the batch.
                solvable = np.abs(np.linalg.det(J)) > 1e-300
                J[~solvable] = np.eye(6)
                step[idx[solvable]] = np.linalg.solve(J[solvable], -residual[idx[solvable], :, None])[..., 0]
        p = p + (R @ step[:, :3, None])[..., 0]
        R = R @ Rotation.from_rotvec(step[:, 3:]).as_matrix()
    # A solution further from the start than the forward solver accepts is another assembly mode.
    max_jump_m = MAX_JUMP[0] * anchor_length_scale(geometry.base_anchors, geometry.platform_anchors)
    jumped = (np.linalg.norm(p - p_guess, axis=-1) > max_jump_m) | (
        np.linalg.norm(_log3(np.swapaxes(R_guess, -1, -2) @ R), axis=-1) > MAX_JUMP[1])
    T_pt = geometry.T_platform_tcp
    R_pt, p_pt = np.asarray(T_pt.rotation), np.asarray(T_pt.translation)
    d_tcp = g[:, PARAMETER_SLICES["tcp_offset"]]
    R_true = (R @ R_pt) @ Rotation.from_rotvec(d_tcp[:, 3:]).as_matrix()
    p_true = p + (R @ (p_pt + d_tcp[:, :3])[..., None])[..., 0]
    R_nom, p_nom = R0 @ R_pt, p0 + R0 @ p_pt
    R_err = R_nom.T @ R_true
    p_err = np.einsum("nj,ji->ni", p_true - p_nom, R_nom)
    return _log6_rt(R_err, p_err), ~active & ~jumped


@dataclass(frozen=True, eq=False)
class MonteCarloResult:
    """Monte Carlo TCP errors at one pose.

    Attributes
    ----------
    mean, std : ndarray, shape (6,)
        Sample mean and standard deviation of ``xi_tcp`` [m, rad].
    covariance : ndarray, shape (6, 6)
        Sample covariance.
    n_samples : int
        Number of samples ``M`` drawn.
    n_failed : int
        Samples whose perturbed machine had no forward-kinematics solution
        near the nominal pose (at or across a singularity); excluded from the
        statistics and reported.
    """

    mean: np.ndarray
    std: np.ndarray
    covariance: np.ndarray
    n_samples: int
    n_failed: int = 0

    @property
    def position_std(self) -> float:
        """RMS radial position error [m]."""
        return float(np.sqrt(np.trace(self.covariance[:3, :3])))

    @property
    def orientation_std(self) -> float:
        """RMS orientation error [rad]."""
        return float(np.sqrt(np.trace(self.covariance[3:, 3:])))


def monte_carlo(
    geometry: HexapodGeometry,
    sources: Sequence[ErrorSource],
    pose: np.ndarray | None = None,
    *,
    n_samples: int = 100_000,
    seed: int = 0,
    chunk: int = 25_000,
) -> MonteCarloResult:
    """Nonlinear Monte Carlo TCP error statistics at one platform pose ``(7,)`` (default home)."""
    if not (isinstance(n_samples, int) and n_samples >= 2):
        raise ConfigError(f"n_samples: {n_samples!r}; expected an integer >= 2")
    pose = np.asarray(geometry.home_pose if pose is None else pose, dtype=float)
    rng = np.random.default_rng(seed)
    total = np.zeros(6)
    outer = np.zeros((6, 6))
    done = used = 0
    while done < n_samples:
        m = min(chunk, n_samples - done)
        g = sample_geometry_errors(geometry, sources, pose, m, rng)
        xi, ok = perturbed_tcp_errors(geometry, pose, g)
        xi = xi[ok]
        total += xi.sum(axis=0)
        outer += xi.T @ xi
        done += m
        used += len(xi)
    if used < 2:
        raise KinematicsError(
            f"pose {np.round(pose, 6).tolist()}: no Monte Carlo sample solved; "
            "the pose is at a singularity"
        )
    mean = total / used
    cov = (outer - used * np.outer(mean, mean)) / (used - 1)
    return MonteCarloResult(mean, np.sqrt(np.diag(cov)), cov, done, done - used)


@dataclass(frozen=True, eq=False)
class Validation:
    """Linear vs Monte Carlo comparison over a set of poses.

    Attributes
    ----------
    poses : ndarray, shape (N, 7)
    linear_std, mc_std : ndarray, shape (N, 6)
        Standard deviations of ``xi_tcp`` [m, rad].
    delta : ndarray, shape (N, 6)
        JCGM 101 numerical tolerance of the linear std.
    condition : ndarray, shape (N,)
        Condition number of the IK Jacobian (singularity proximity).
    rel_tol : float
        Relative agreement bound on the std.
    n_samples : int
        Monte Carlo samples per pose.
    failed : ndarray, shape (N,)
        Samples per pose with no forward-kinematics solution (near a singularity).
    """

    poses: np.ndarray
    linear_std: np.ndarray
    mc_std: np.ndarray
    delta: np.ndarray
    condition: np.ndarray
    rel_tol: float
    n_samples: int
    failed: np.ndarray

    @property
    def relative_difference(self) -> np.ndarray:
        """``(s_MC - s_lin) / s_lin`` ``(N, 6)``."""
        return (self.mc_std - self.linear_std) / self.linear_std

    @property
    def agree(self) -> np.ndarray:
        """``(N,)``: all six std agree within ``max(delta, rel_tol * s_lin)`` and every sample solved."""
        bound = np.maximum(self.delta, self.rel_tol * self.linear_std)
        return np.all(np.abs(self.mc_std - self.linear_std) <= bound, axis=-1) & (self.failed == 0)

    def disagreements(self) -> list[str]:
        """One line per pose that does not agree, with its condition number."""
        lines = []
        for k in np.flatnonzero(~self.agree):
            worst = float(np.max(np.abs(self.relative_difference[k])))
            lines.append(f"pose {k} {np.round(self.poses[k], 4).tolist()}: std differs by "
                         f"{100 * worst:.1f} % (condition number {self.condition[k]:.3g}, "
                         f"{int(self.failed[k])} of {self.n_samples} samples unsolved)")
        return lines


def validate_linear(
    geometry: HexapodGeometry,
    sources: Sequence[ErrorSource],
    poses: np.ndarray,
    *,
    n_samples: int = 20_000,
    seed: int = 0,
    rel_tol: float = 0.05,
    n_digits: int = 2,
) -> Validation:
    """Compare linear and Monte Carlo TCP std at each platform pose ``(N, 7)``; never raises on disagreement.

    A pose where no sample solves (at a singularity) gets ``mc_std = inf``.
    """
    poses = np.atleast_2d(np.asarray(poses, dtype=float))
    linear = static_budget(geometry, sources, poses).combined_std
    mc = np.empty_like(linear)
    failed = np.zeros(len(poses), dtype=int)
    for k, pose in enumerate(poses):
        try:
            result = monte_carlo(geometry, sources, pose, n_samples=n_samples, seed=seed + k)
            mc[k], failed[k] = result.std, result.n_failed
        except KinematicsError:
            mc[k], failed[k] = np.inf, n_samples
    condition, _ = singularity_measures(ik_jacobian(geometry.base_anchors, geometry.platform_anchors, poses))
    positive = linear > 0
    delta = np.where(positive, numerical_tolerance(np.where(positive, linear, 1.0), n_digits), 0.0)
    return Validation(poses, linear, mc, delta, condition, rel_tol, n_samples, failed)


def standard_error_of_std(std: np.ndarray, n_samples: int) -> np.ndarray:
    """Approximate standard error ``s / sqrt(2 (M - 1))`` of a sample std of ``M`` normal draws."""
    return np.asarray(std) / math.sqrt(2 * (n_samples - 1))
