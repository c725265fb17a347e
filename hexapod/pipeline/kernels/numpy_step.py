"""The estimator's step in numpy: every case (start, gated, saturated, out of stroke, FK failure).

One step at time ``t_k``:

1. predict the six strut filters over the step's own length (exact
   discretisation, :mod:`hexapod.pipeline.bank`);
2. subtract the coupling ``c = −L|u̇|² − u·g`` from each accelerometer
   reading (:mod:`kinematics.strut_motion`), computed from the previous pose
   and the predicted strut rates — the approximation: the pose lags by one
   sample, which the ``u̇·dt`` advance corrects to first order, and the
   platform twist comes from the filters' rates through ``J⁻¹`` of the
   previous pose;
3. update with the encoder and the corrected accelerometer, each channel
   gated by its NIS (rejections are flagged, never silent); an accelerometer
   the estimator marked unusable (saturated, faulty) is left out;
4. forward kinematics of the six fused strut-end lengths, warm-started from
   the previous pose; the length covariance (diagonal: the strut filters are
   independent) is carried to the TCP pose by the linear law
   ``Σ_tcp = Ad · J⁻¹ Σ_L J⁻ᵀ · Adᵀ``, ``Ad = Ad(T_platform_tcp⁻¹)``.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from hexapod.errors import KinematicsError
from hexapod.io.results import PoseFlag
from hexapod.pipeline.bank import (
    BankUpdate,
    bank_length_variances,
    bank_lengths,
    bank_predict,
    bank_rates,
    bank_update,
    restart_states,
)
from hexapod.pipeline.kernels.context import (
    NEAR_SINGULAR_CONDITION,
    Sample,
    StepContext,
    pose_kinematics,
)
from hexapod.pipeline.results import PoseEstimate, strut_flags
from hexapod.pipeline.state import EstimatorState
from kinematics.covariance import linear_tcp_covariance
from kinematics.se3 import se3_to_xyzquat
from kinematics.strut_motion import coupling_from_twist_inputs

_INFINITE = np.diag(np.full(6, np.inf))
_INFINITE.setflags(write=False)


def start(context: StepContext, state: EstimatorState, sample: Sample) -> np.ndarray:
    """Start (or restart) the six filters on ``sample``; return the coupling of its update.

    The first start: the pose is FK of the encoders from home (home if that
    fails); the filters start at the encoder lengths, at rest, the
    accelerometer bias at the reading less the gravity along the strut, with
    the prior covariance. A restart (after a time gap) keeps what the filters
    learnt (:func:`~hexapod.pipeline.bank.restart_states`) under a prior wide
    on the motion, and the pose as the FK warm start.
    """
    model = context.model(context.dt)
    state.epoch += 1
    state.model = model
    state.common_case = False
    state.rejections[:] = 0
    if state.k > 0:
        state.x = restart_states(model, state.x, sample.encoders, np.full(6, True))
        state.P = model.P_steady.copy() if model.P_steady is not None else context.P_restart.copy()
        state.x_prior, state.P_prior = state.x, state.P
        return state.c0
    try:
        result = context.solver.solve(sample.encoders, guess=context.home_pose)
        pose = se3_to_xyzquat(result.pose)
    except KinematicsError:
        pose = context.home_pose.copy()
    kin = pose_kinematics(context, pose)
    state.pose, state.J_inv = pose, kin.J_inv
    c0 = coupling_from_twist_inputs(kin.R, kin.L, kin.u, kin.J_inv, context.b_skews, np.zeros(6))
    names = model.state_names
    x0 = np.zeros((6, model.n))
    x0[:, names.index("x_m")] = sample.encoders
    x0[:, names.index("b_a")] = np.where(sample.accel_ok, sample.accels - c0, 0.0)
    state.t0 = sample.t
    state.c0 = c0
    state.x = x0
    state.P = model.P_steady.copy() if model.P_steady is not None else context.P0.copy()
    state.x_prior, state.P_prior = state.x, state.P
    return state.c0


def _predict(context: StepContext, state: EstimatorState, sample: Sample) -> np.ndarray:
    """Predict over the step to ``sample.t``; return the coupling of the update."""
    model = context.model(sample.t - state.t)
    state.model = model
    state.x, state.P = bank_predict(model, state.x, state.P)
    state.x_prior, state.P_prior = state.x, state.P
    if not context.settings.coupling:
        return state.c0
    kin = pose_kinematics(context, state.pose)
    return coupling_from_twist_inputs(kin.R, kin.L, kin.u, state.J_inv, context.b_skews,
                                      bank_rates(model, state.x), model.dt)


def update_flags(update: BankUpdate, saturated: np.ndarray) -> int:
    """The flag bits of a bank update: rejections, re-syncs, saturation."""
    flags = 0
    if update.rejected.any() or update.resync.any() or saturated.any():
        flags |= strut_flags(update.rejected[:, 0], PoseFlag.ENCODER_REJECTED)
        flags |= strut_flags(update.resync, PoseFlag.ENCODER_REJECTED | PoseFlag.RESTART)
        flags |= strut_flags(update.rejected[:, 1] & ~saturated, PoseFlag.ACCEL_REJECTED)
        flags |= strut_flags(saturated, PoseFlag.ACCEL_SATURATED)
    return flags


def numpy_step(context: StepContext, state: EstimatorState, sample: Sample
               ) -> tuple[EstimatorState, PoseEstimate]:
    """Fuse one sample (any case) into ``state``; return it and the estimate."""
    restart = sample.restart or state.k == 0
    c = start(context, state, sample) if restart else _predict(context, state, sample)
    model = state.model
    assert model is not None
    z = np.empty((6, 2))
    z[:, 0] = sample.encoders
    z[:, 1] = sample.accels - c
    result = bank_update(model, state.x, state.P, z, accel_ok=sample.accel_ok, gate=context.gate,
                         rejections=state.rejections, max_rejections=context.settings.max_rejections,
                         P0=context.P_restart, r_accel_factor=state.r_accel_factor,
                         encoder_gate=state.encoder_gate)
    state.x, state.P, state.rejections = result.x, result.P, result.rejections
    state.common_case = False
    state.innovations, state.innovation_variances = result.y, result.S_diag
    state.restarted = np.full(6, True) if restart else result.resync
    state.used = result.use
    flags = sample.flags | update_flags(result, sample.saturated)
    if restart:
        flags |= PoseFlag.RESTART
    state.t = sample.t
    state.k += 1
    return state, finish(context, state, result.nis, result.use.sum(axis=1), flags,
                         sample.encoders)


def lean_on_encoder(L: np.ndarray, var: np.ndarray, encoders: np.ndarray, factor: np.ndarray,
                    mismatch: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Fused lengths moved toward the encoders where the model is found wrong.

    A strut in mismatch keeps ``1/f`` of its model's correction to the
    encoder (``f``: the monitor's de-weighting of its accelerometer), and the
    part given up joins its variance: the estimate degrades toward the
    encoder, smoothly, and says how much less it knows.
    """
    keep = np.where(mismatch, 1.0 / factor, 1.0)
    correction = L - encoders
    dropped = correction * (1.0 - keep)
    return encoders + keep * correction, var + dropped * dropped


def finish(context: StepContext, state: EstimatorState, nis: np.ndarray, dof: np.ndarray,
           flags: int, encoders: np.ndarray) -> PoseEstimate:
    """Solve FK of the fused lengths, propagate the covariance, build the estimate."""
    model = state.model
    assert model is not None
    L = bank_lengths(model, state.x)
    var = bank_length_variances(model, state.P)
    if state.mismatch.any():
        L, var = lean_on_encoder(L, var, encoders, state.r_accel_factor, state.mismatch)
    outside = (L < context.length_min) | (L > context.length_max)
    covariance = _INFINITE
    if outside.any():
        flags |= strut_flags(outside, PoseFlag.OUT_OF_STROKE) | PoseFlag.NO_POSE
    else:
        try:
            result = context.solver.solve(L, guess=state.pose)
        except KinematicsError:
            flags |= PoseFlag.NO_POSE
        else:
            if result.condition > NEAR_SINGULAR_CONDITION:
                flags |= PoseFlag.NEAR_SINGULAR
            pose = se3_to_xyzquat(result.pose)
            kin = pose_kinematics(context, pose)
            state.pose, state.J_inv = pose, kin.J_inv
            covariance = linear_tcp_covariance(kin.J_inv, np.diag(var), context.Ad_tcp_platform)
    if covariance is _INFINITE:
        covariance = _INFINITE.copy()
    platform = pin.XYZQUATToSE3(state.pose) if flags & PoseFlag.NO_POSE else result.pose
    return PoseEstimate(t=state.t, pose=platform * context.T_platform_tcp, covariance=covariance,
                        platform_pose=platform, lengths=L, length_covariance=np.diag(var),
                        length_rates=bank_rates(model, state.x), nis=nis, nis_dof=dof,
                        flags=int(flags))


__all__ = ["finish", "lean_on_encoder", "numpy_step", "start", "update_flags"]
