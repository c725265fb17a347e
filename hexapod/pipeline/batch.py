"""Batch estimation of a whole recording: the causal pass and the segmented RTS smoother.

The causal pass is the estimator's step sample by sample, run by the compiled
scan (:mod:`hexapod.pipeline.causal`; batch and streaming give the same
numbers). The smoother runs the Rauch–Tung–Striebel recursion
(:mod:`hexapod.pipeline.smoothing`) over the six strut filters' stored priors
and posteriors, with each step's own transition,
and never across a break: where a strut's filter restarted, its encoder was
rejected, or its sensor failed, the strut's trajectory is split and each
segment smoothed on its own (a smoother run backwards through a restart drags
the restart's jump into every earlier row). Then FK of all smoothed lengths at
once, warm-started from the causal poses.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from estimation.errors import ConfigError, DataError
from estimation.faults import FaultReport, SensorFault, encoder_step_spans
from hexapod.edge_rules import check_accel_units as edge_check_accel_units
from hexapod.edge_rules import check_time
from hexapod.io.recording import Recording
from hexapod.io.results import PoseFlag
from hexapod.pipeline.causal import CausalArrays, causal_chunks, causal_pass
from hexapod.pipeline.edge import RecordingSamples, recording_samples
from hexapod.pipeline.guard import StrutGuards, guard_trajectory
from hexapod.pipeline.identify import identify_machine
from hexapod.pipeline.prepass import ACCEL_FAULTS, Prepass, prepass
from hexapod.pipeline.results import EstimatedTrajectory
from hexapod.pipeline.smoothing import smooth_history
from kinematics import ik_jacobian, rt_to_xyzquat, tcp_adjoint, xyzquat_to_rt
from kinematics.covariance import linear_tcp_covariance

if TYPE_CHECKING:
    from hexapod.geometry import HexapodGeometry
    from hexapod.pipeline.settings import EstimatorSettings
    from hexapod.pipeline.streaming import StreamingEstimator


def tcp_covariance(
    J_lengths_pose: np.ndarray, length_covariance: np.ndarray, T_platform_tcp: pin.SE3
) -> np.ndarray:
    """Linearised TCP covariance ``(..., 6, 6)`` from the length covariance ``(..., 6, 6)``.

    ``Σ_platform = J⁻¹ Σ_L J⁻ᵀ`` (implicit-function theorem on ``L(T) = L``),
    then ``Σ_tcp = Ad Σ_platform Adᵀ`` with ``Ad = Ad(T_platform_tcp⁻¹)``,
    because ``T exp(ξ) T_pc = T T_pc exp(Ad(T_pc⁻¹) ξ)``.
    """
    return linear_tcp_covariance(np.linalg.inv(J_lengths_pose), length_covariance,
                                 tcp_adjoint(T_platform_tcp))


def _progress(n: int, enabled: bool):  # type: ignore[no-untyped-def]
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(total=n, unit="sample", unit_scale=True, mininterval=0.5, leave=False)


def check_accel_units(estimator: StreamingEstimator, recording: Recording) -> None:
    """Refuse accelerometer columns whose rest level belongs to another unit or a flipped
    axis: :func:`hexapod.edge_rules.check_accel_units` with the estimator's machine and sensors
    (the command line's check, the same numbers)."""
    check_recording(estimator.settings, estimator.hexapod.geometry, recording, time=False)


def check_recording(settings: EstimatorSettings, geometry: HexapodGeometry, recording: Recording,
                    *, time: bool = True) -> None:
    """The edge's checks before any pass: a time that does not increase (the reader's rule and
    message, naming the row) and accelerometer columns in another unit are refused."""
    if time:
        check_time(recording.t, recording.source, rules=settings.time_rules)
    edge_check_accel_units(recording.t, recording.accels, geometry,
                           accel_units=settings.accel_units,
                           accelerometers=settings.accelerometers,
                           warmup_s=settings.warmup_s, source=recording.source)


def prepare_recording(estimator: StreamingEstimator, recording: Recording, *,
                      smooth: bool = False, progress: bool = False, identify: bool | None = None,
                      before: Prepass | None = None
                      ) -> tuple[Recording, RecordingSamples, FaultReport | None]:
    """Check ``recording``, correct its encoders, identify if asked, find its faults.

    Returns the corrected recording, its samples at the edge (the estimator's
    nominal period set to the recording's) and the fault report (None with
    fault detection off). ``before`` is the recording's pre-pass when the
    caller has it already (:func:`hexapod.pipeline.prepass.prepass`, of the
    recording as corrected and checked at the edge, as
    :func:`hexapod.pipeline.service.prepare` does: the checks are not run again).
    See :meth:`PoseEstimator.run`.
    """
    if not isinstance(recording, Recording):
        raise DataError(f"recording: {recording!r}; expected a hexapod.io.Recording "
                        "(read_recording(path))")
    if len(recording) < 2:
        raise DataError(f"{recording.source}: {len(recording)} sample(s); expected at least 2")
    if smooth and estimator.settings.filter_mode != "full":
        raise ConfigError("smooth: needs filter_mode 'full' (the steady filter keeps no "
                          "covariance history)")
    if before is None:
        # Before the pre-pass and identification: a time that does not increase (the
        # reader's rule and message, naming the row) or a column in another unit is
        # refused at once. A caller with the pre-pass has checked the recording already.
        check_recording(estimator.settings, estimator.hexapod.geometry, recording)
    # The model file's encoder corrections, on the whole recording (the plays'
    # start looked up from the first motion, as a batch can).
    recording = estimator.corrections.apply(recording)
    if identify is None:
        identify = not estimator.settings.identified
    # One pre-pass serves identification and the fault flags (it does not
    # depend on the strut models identification replaces).
    if before is None and (identify or estimator.settings.faults is not None):
        before = prepass(estimator.hexapod, recording, estimator.settings, estimator.solver)
    if identify:
        estimator.set_model(identify_machine(estimator.hexapod, recording, estimator.settings,
                                             solver=estimator.solver, progress=progress,
                                             before=before))
    estimator.set_dt(recording.dt)
    faults = None if before is None else before.faults
    sensor_faulty = accel_faulty = None
    if faults is not None:
        # Batch: the offline bits (each fault from the start of the evidence
        # that decided it), so no row that saw the fault goes unflagged.
        fault_bits = np.ascontiguousarray(faults.offline_bits.T)
        jumps = (fault_bits & int(SensorFault.ENCODER_JUMP | SensorFault.ENCODER_SLIP)) != 0
        # From a jump of the count until it is undone (a slip: to the end), the reading is
        # in doubt.
        # With the accelerometers' readings, a glitch the strut moved through closes where
        # the reading is back on the motion's track (the readings as measured: the coupling
        # the pre-pass removes is computed from the encoders, which the glitch spoils).
        sensor_faulty = (fault_bits != 0) | encoder_step_spans(
            recording.encoders, jumps, accelerations=_guard_accels(estimator, recording),
            dt=recording.dt)
        accel_faulty = (fault_bits & ACCEL_FAULTS) != 0
    return recording, recording_samples(estimator, recording, sensor_faulty, accel_faulty), faults


def run_recording(
    estimator: StreamingEstimator, recording: Recording, *, smooth: bool = False,
    progress: bool = False, identify: bool | None = None, before: Prepass | None = None,
) -> tuple[EstimatedTrajectory, EstimatedTrajectory | None]:
    """Estimate every sample of ``recording``: ``(causal, smoothed or None)``.

    See :meth:`PoseEstimator.run`; the smoothed estimate reuses the causal
    pass, so asking for both costs one pass and one smoothing. ``before``: as
    :func:`prepare_recording`.
    """
    recording, samples, faults = prepare_recording(estimator, recording, smooth=smooth,
                                                   progress=progress, identify=identify,
                                                   before=before)
    bar = _progress(len(recording), progress)
    try:
        out, F_table = causal_pass(estimator, samples, history=smooth, bar=bar)
    finally:
        if bar is not None:
            bar.close()
    causal = _trajectory(estimator, recording.t, out, faults)
    accels = _guard_accels(estimator, recording)
    guarded = guard_trajectory(StrutGuards(estimator.hexapod.geometry, estimator.settings,
                                           estimator.dt), causal, recording.encoders, accels,
                               estimator.solver)
    if not smooth:
        return guarded, None
    assert out.history is not None
    C_pos = estimator.context.model(estimator.dt).C[:, 0]
    assert out.covariance_history is not None
    x_s, variances_s = smooth_history(out.history, out.covariance_history, F_table, C_pos)
    del out  # the history (10 kB a sample) is not needed any more
    lengths_s = np.einsum("ij,kij->ki", C_pos, x_s)
    smoothed = _smoothed_poses(estimator, recording, causal, lengths_s, variances_s)
    return guarded, guard_trajectory(StrutGuards(estimator.hexapod.geometry, estimator.settings,
                                                 estimator.dt), smoothed, recording.encoders,
                                     accels, estimator.solver)


def _guard_accels(estimator: StreamingEstimator, recording: Recording) -> np.ndarray:
    """The recording's accelerometers in m/s² as the guard reads them (NaN where saturated),
    the same conversion as a streamed sample's."""
    acc, saturated = estimator.accelerations(recording.accels, recording.temperatures)
    return np.where(saturated, np.nan, acc)


def run_recording_chunks(estimator: StreamingEstimator, recording: Recording, chunk: int, *,
                         progress: bool = False, identify: bool | None = None,
                         before: Prepass | None = None) -> Iterator[EstimatedTrajectory]:
    """The causal estimate of ``recording`` in pieces of ``chunk`` samples (see
    :meth:`PoseEstimator.run_chunks`; ``before`` as :func:`prepare_recording`)."""
    if not (isinstance(chunk, int) and chunk >= 1):
        raise DataError(f"chunk: {chunk!r}; expected a number of samples >= 1")
    recording, samples, faults = prepare_recording(estimator, recording, progress=progress,
                                                   identify=identify, before=before)
    bar = _progress(len(recording), progress)
    accels = _guard_accels(estimator, recording)
    guards = StrutGuards(estimator.hexapod.geometry, estimator.settings, estimator.dt)
    try:
        for start, out in causal_chunks(estimator, samples, chunk, bar=bar):
            stop = start + len(out.flags)
            piece = _trajectory(estimator, recording.t[start:stop], out, None if faults is None
                                else faults.window(start, stop))
            yield guard_trajectory(guards, piece, recording.encoders[start:stop],
                                   accels[start:stop], estimator.solver)
    finally:
        if bar is not None:
            bar.close()


def _tcp_poses(estimator: StreamingEstimator, platform: np.ndarray) -> np.ndarray:
    """TCP XYZQUAT ``(N, 7)`` of platform XYZQUAT ``(N, 7)`` (NaN rows stay NaN)."""
    T_pc = estimator.hexapod.geometry.T_platform_tcp
    R, p = xyzquat_to_rt(platform)
    return rt_to_xyzquat(R @ T_pc.rotation, p + R @ T_pc.translation)


def _trajectory(estimator: StreamingEstimator, t: np.ndarray, out: CausalArrays,
                faults: object) -> EstimatedTrajectory:
    """The causal trajectory of the pass's arrays (``NO_POSE`` rows NaN)."""
    no_pose = (out.flags & PoseFlag.NO_POSE) != 0
    poses = _tcp_poses(estimator, out.platform)
    poses[no_pose] = np.nan
    out.covariances[no_pose] = np.nan
    return EstimatedTrajectory(t, poses, out.covariances, out.platform, out.lengths,
                               out.variances, out.nis, out.flags, faults=faults)


def _smoothed_poses(estimator: StreamingEstimator, recording: Recording, causal: EstimatedTrajectory,
                    lengths_s: np.ndarray, variances_s: np.ndarray) -> EstimatedTrajectory:
    """FK and TCP covariance of the smoothed strut-end lengths and variances ``(N, 6)``."""
    n = len(recording)
    fk = estimator.solver.solve_batch(lengths_s, guess=causal.platform_poses)
    ok = fk.ok
    platform_s = np.where(ok[:, None], fk.poses, np.nan)
    covariances_s = np.full((n, 6, 6), np.nan)
    g = estimator.hexapod.geometry
    if ok.any():
        J = ik_jacobian(g.base_anchors, g.platform_anchors, platform_s[ok])
        covariances_s[ok] = tcp_covariance(J, variances_s[ok][:, :, None] * np.eye(6),
                                           g.T_platform_tcp)
    tcp_s = _tcp_poses(estimator, np.where(ok[:, None], platform_s, g.home_pose))
    tcp_s[~ok] = np.nan
    flags_s = causal.flags | np.where(ok, 0, int(PoseFlag.NO_POSE))
    return EstimatedTrajectory(recording.t, tcp_s, covariances_s, platform_s, lengths_s,
                               variances_s, causal.nis, flags_s, smoothed=True,
                               faults=causal.faults)


__all__ = ["check_accel_units", "check_recording", "prepare_recording", "run_recording",
           "run_recording_chunks", "tcp_covariance"]
