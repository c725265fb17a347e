"""The six struts' physics guard (:mod:`estimation.consistency.guard`), batch and streaming.

After the filters (and the monitor) each strut's fused length may depart from
its encoder by no more than its physics allows: its mode range's floor, the
model file's nut process and the encoder's noise. The strut end's
acceleration for the envelope is the reading less the gravity along the strut
at the estimated pose and less the first sample's (the recording starts at
rest: that is the bias). Where a strut's departure is clipped the row's
lengths change, so its pose is solved again from them (warm-started from the
filters' pose), its length variance grows by the square of what was clipped,
and the row is flagged ``MODEL_MISMATCH`` with the strut's bit.

:func:`guard_trajectory` (a batch, or a piece of one with the state carried)
and :meth:`StrutGuards.step` (one estimate) decide the same: the envelope is
the same sliding maximum, the bound the same arithmetic.
"""

from __future__ import annotations

from dataclasses import replace
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin
from scipy.ndimage import maximum_filter1d

from estimation.consistency.guard import GuardSpec, allowance
from hexapod.io.results import PoseFlag
from hexapod.pipeline.results import EstimatedTrajectory, PoseEstimate, strut_flags_rows
from kinematics import ik_jacobian, rt_to_xyzquat, tcp_adjoint, xyzquat_to_rt
from kinematics.covariance import linear_tcp_covariance
from kinematics.strut_motion import GRAVITY_BASE

if TYPE_CHECKING:
    from hexapod.geometry import HexapodGeometry
    from hexapod.pipeline.settings import EstimatorSettings
    from kinematics.forward import ForwardSolver

__all__ = ["UNJUDGED", "StrutGuards", "guard_specs", "guard_trajectory"]

#: Rows the guard does not judge: their encoder is not to be trusted (a rejected or
#: faulty reading would pull the estimate toward itself).
UNJUDGED = int(PoseFlag.NO_POSE | PoseFlag.ENCODER_REJECTED | PoseFlag.SENSOR_FAULT)


def guard_specs(settings: EstimatorSettings) -> tuple[GuardSpec, ...]:
    """The guard of each strut: the mode range's floor, its nut process and encoder noise."""
    return tuple(GuardSpec(floor_hz=r[0], nut_std_m=f.nut_std_m,
                           noise_std_m=float(np.sqrt(f.r_encoder)))
                 for f, r in zip(settings.filters, settings.mode_range_hz, strict=True))


def _gravity_coupling(anchors: tuple[np.ndarray, np.ndarray], R: np.ndarray, p: np.ndarray
                      ) -> np.ndarray:
    """``-u·g`` along each strut ``(..., 6)`` [m/s²] at platform rotations ``(..., 3, 3)`` and
    positions ``(..., 3)``: :func:`~kinematics.strut_motion.coupling_from_rates` of a strut at
    rest (``u̇ = 0``), the same arithmetic for a batch and for one stream sample."""
    platform_anchors, base_anchors = anchors
    s = platform_anchors @ np.swapaxes(R, -1, -2) + (p[..., None, :] - base_anchors)
    return -(s @ GRAVITY_BASE) / np.sqrt((s * s).sum(axis=-1))


class StrutGuards:
    """The guard's state over a stream or a run: the envelope's window and the bias.

    Parameters
    ----------
    geometry
        The machine (anchors, TCP offset).
    settings
        The estimator's settings (mode range, strut models).
    dt
        Nominal sample period [s].
    """

    def __init__(self, geometry: HexapodGeometry, settings: EstimatorSettings, dt: float) -> None:
        self.geometry = geometry
        #: ``(platform, base)`` anchors ``(6, 3)`` [m], for the gravity along each strut.
        self.anchors = (np.ascontiguousarray(geometry.platform_anchors, dtype=float),
                        np.ascontiguousarray(geometry.base_anchors, dtype=float))
        specs = guard_specs(settings)
        first = specs[0]
        self.n_sigma = first.n_sigma
        self.scale = np.array([s.scale for s in specs])
        self.offset = np.array([s.play_m + s.random_m for s in specs])
        # One window for all six: the softest floor's (a longer window's maximum is no smaller,
        # so a stiffer strut's bound stays valid).
        self.window = max(s.window(float(dt)) for s in specs)
        self.reset()

    def reset(self) -> None:
        """Forget the envelope and the bias (a new stream or run)."""
        #: ``|a|`` of the last ``window`` samples ``(6, window)``, the newest last.
        self.recent = np.zeros((6, self.window))
        self.bias: np.ndarray | None = None

    def _strut_end(self, platform: np.ndarray, accels: np.ndarray, posed: np.ndarray
                   ) -> np.ndarray:
        """``|a|`` ``(N, 6)`` [m/s²]: readings less gravity at the poses ``(N, 7)`` and less the
        bias (0 where unknown and on rows not ``posed``)."""
        free = np.full(accels.shape, np.nan)
        if posed.any():
            R, p = xyzquat_to_rt(platform[posed])
            free[posed] = accels[posed] - _gravity_coupling(self.anchors, R, p)
        start = 0
        if self.bias is None:
            first = np.flatnonzero(np.all(np.isfinite(free), axis=-1))
            if first.size == 0:
                return np.zeros_like(free)
            start = int(first[0])
            self.bias = free[start].copy()
        a = np.fmax(np.abs(free - self.bias), 0.0)
        a[:start] = 0.0  # before the bias is known, as a stream sees them
        return a

    def judge(self, platform: np.ndarray, departures: np.ndarray, accels: np.ndarray,
              flags: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(departures after the guard, bounds, active)``, each ``(N, 6)``; state carried on.

        ``flags`` ``(N,)``: rows without a pose count as no acceleration; rows with
        :data:`UNJUDGED` bits are not judged, as :meth:`step` does.
        """
        a = self._strut_end(platform, accels, (flags & PoseFlag.NO_POSE) == 0)
        departures = np.where(((flags & UNJUDGED) == 0)[:, None], departures, np.nan)
        w = self.window
        full = np.concatenate([self.recent[:, 1:].T, a])
        # Causal sliding maximum over the last w samples (this one included).
        env = maximum_filter1d(full, size=w, axis=0, origin=(w - 1) // 2, mode="constant",
                               cval=0.0)[w - 1:]
        self.recent = np.ascontiguousarray(full[-w:].T)
        return self._decide(departures, env)

    def _decide(self, departures: np.ndarray, envelope: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        bound = allowance(envelope, self.scale, self.offset)
        active = (np.abs(departures) > bound) & np.isfinite(departures)
        return np.where(active, np.copysign(bound, departures), departures), bound, active

    def step(self, estimate: PoseEstimate, encoders: np.ndarray, accels: np.ndarray,
             solver: ForwardSolver) -> PoseEstimate:
        """One streaming estimate, guarded (unchanged when no strut departs too far)."""
        # _strut_end for one estimate, inline (a stream's step is microseconds): a row without
        # a pose, or before the bias is known, counts as no acceleration, as in a batch.
        recent = self.recent
        recent[:, :-1] = recent[:, 1:]
        if estimate.ok:
            T = estimate.platform_pose
            free = accels - _gravity_coupling(self.anchors, T.rotation, T.translation)
            if self.bias is None and np.isfinite(free).all():
                self.bias = free.copy()
            if self.bias is not None:
                recent[:, -1] = np.fmax(np.abs(free - self.bias), 0.0)
            else:
                recent[:, -1] = 0.0
        else:
            recent[:, -1] = 0.0
        if estimate.flags & UNJUDGED:
            return estimate
        departures = estimate.lengths - encoders
        envelope = recent.max(axis=1)
        if not (np.abs(departures) > allowance(envelope, self.scale, self.offset)).any():
            return estimate
        out, bound, active = self._decide(departures, envelope)
        platform = pin.SE3ToXYZQUAT(estimate.platform_pose)
        variances = np.diag(estimate.length_covariance)[None].copy()
        excess = np.abs(estimate.lengths - encoders) - bound
        new_platform, tcp, cov, var, ok = _regather(self.geometry, solver, (encoders + out)[None],
                                                    variances, excess[None], active[None],
                                                    platform[None])
        if not ok[0]:
            return estimate
        flags = estimate.flags | int(strut_flags_rows(active[None], PoseFlag.MODEL_MISMATCH)[0])
        return replace(estimate, pose=pin.XYZQUATToSE3(tcp[0]),
                       platform_pose=pin.XYZQUATToSE3(new_platform[0]), covariance=cov[0],
                       lengths=encoders + out, length_covariance=np.diag(var[0]), flags=flags)


def _regather(geometry: HexapodGeometry, solver: ForwardSolver, lengths: np.ndarray,
              variances: np.ndarray, excess: np.ndarray, active: np.ndarray, guess: np.ndarray
              ) -> tuple[np.ndarray, ...]:
    """Poses, TCP poses, TCP covariances, variances of guarded rows ``(M, ...)`` and the
    rows ``(M,)`` whose pose could be solved (the others keep the filters' estimate).

    A clipped strut's variance grows by the square of what the clip removed: the
    estimate moved by that much, and it goes to zero at the bound (no jump there).
    """
    var = variances + np.where(active, excess * excess, 0.0)
    fk = solver.solve_batch(lengths, guess=guess)
    ok = np.asarray(fk.ok, dtype=bool)
    platform = np.where(ok[:, None], fk.poses, guess)
    J = ik_jacobian(geometry.base_anchors, geometry.platform_anchors, platform)
    cov = linear_tcp_covariance(np.linalg.inv(J), var[:, :, None] * np.eye(6),
                                tcp_adjoint(geometry.T_platform_tcp))
    R, p = xyzquat_to_rt(platform)
    T_pc = geometry.T_platform_tcp
    tcp = rt_to_xyzquat(R @ T_pc.rotation, p + R @ T_pc.translation)
    return platform, tcp, cov, var, ok


def guard_trajectory(guards: StrutGuards, trajectory: EstimatedTrajectory, encoders: np.ndarray,
                     accels: np.ndarray, solver: ForwardSolver) -> EstimatedTrajectory:
    """``trajectory`` ``(N rows)`` guarded against its encoders and accelerometers ``(N, 6)``.

    ``guards`` carries the state from the piece before (a fresh one for a
    whole run). Rows whose poses cannot be solved again keep the filters'.
    """
    n = len(trajectory.t)
    platform = trajectory.platform_poses
    out, bound, active = guards.judge(platform, trajectory.lengths - encoders, accels,
                                      trajectory.flags)
    rows = np.flatnonzero(active.any(axis=1))
    if rows.size == 0:
        return trajectory
    excess = np.abs(trajectory.lengths - encoders) - bound
    new_platform, tcp, cov, var, ok = _regather(guards.geometry, solver, (encoders + out)[rows],
                                                trajectory.length_variances[rows], excess[rows],
                                                active[rows], platform[rows])
    rows, new_platform, tcp, cov, var = rows[ok], new_platform[ok], tcp[ok], cov[ok], var[ok]
    active = active & np.isin(np.arange(n), rows)[:, None]
    poses, platforms = trajectory.poses.copy(), platform.copy()
    covariances, lengths = trajectory.covariances.copy(), trajectory.lengths.copy()
    variances, flags = trajectory.length_variances.copy(), trajectory.flags.copy()
    poses[rows], platforms[rows], covariances[rows] = tcp, new_platform, cov
    lengths[rows], variances[rows] = (encoders + out)[rows], var
    flags |= strut_flags_rows(active, PoseFlag.MODEL_MISMATCH)
    return replace(trajectory, poses=poses, platform_poses=platforms, covariances=covariances,
                   lengths=lengths, length_variances=variances, flags=flags)
