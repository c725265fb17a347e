"""Estimate a recording every way the accuracy table compares, against its reference.

The rows: encoder lengths only through FK; fused causal; fused smoothed; and
the same two with the gravity/centripetal coupling switched off (only the
gravity at the first sample removed), which shows what the coupling buys.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from estimation.errors import DataError
from hexapod.io.recording import Recording
from hexapod.model import Hexapod
from hexapod.pipeline.accuracy import Accuracy, accuracy
from hexapod.pipeline.batch import check_recording, run_recording
from hexapod.pipeline.estimator import PoseEstimator
from hexapod.pipeline.identify import MachineIdentification, identify_machine
from hexapod.pipeline.prepass import Prepass, prepass
from hexapod.pipeline.results import EstimatedTrajectory
from hexapod.pipeline.settings import EstimatorSettings
from kinematics import rt_to_xyzquat, xyzquat_to_rt
from kinematics.forward import ForwardSolver

#: Row names of the accuracy table, in print order.
ROWS: tuple[str, ...] = (
    "encoder only (FK)",
    "fused, causal",
    "fused, smoothed",
    "fused, causal, no coupling",
    "fused, smoothed, no coupling",
)


@dataclass(frozen=True, eq=False)
class Evaluation:
    """Every estimate of one recording and its accuracy.

    Attributes
    ----------
    encoder_poses
        ``(N, 7)`` TCP poses from FK of the raw encoder lengths.
    trajectories
        Row name -> :class:`EstimatedTrajectory` for the fused rows.
    table
        Row name -> :class:`Accuracy` (empty without a reference).
    skip
        Leading samples left out of the accuracy (the warm-up).
    identification
        The struts' models identified on the recording (None: a model was given).
    """

    encoder_poses: np.ndarray
    trajectories: dict[str, EstimatedTrajectory]
    table: dict[str, Accuracy]
    skip: int
    identification: MachineIdentification | None = None


def encoder_only_poses(
    hexapod: Hexapod, recording: Recording, solver: ForwardSolver
) -> np.ndarray:
    """TCP poses ``(N, 7)`` from a batched FK of the encoder lengths (NaN rows where it fails)."""
    fk = solver.solve_batch(recording.encoders, guess=hexapod.geometry.home_pose)
    R, p = xyzquat_to_rt(np.where(fk.ok[:, None], fk.poses, hexapod.geometry.home_pose))
    T = hexapod.geometry.T_platform_tcp
    tcp = rt_to_xyzquat(R @ T.rotation, p + R @ T.translation)
    tcp[~fk.ok] = np.nan
    return tcp


def evaluate(
    hexapod: Hexapod,
    recording: Recording,
    settings: EstimatorSettings | None = None,
    *,
    solver: ForwardSolver | None = None,
    smooth: bool = True,
    ablation: bool = True,
    progress: bool = False,
    identify: bool | None = None,
    before: Prepass | None = None,
) -> Evaluation:
    """Run the estimates of :data:`ROWS` on ``recording`` (smoothed and no-coupling optional).

    With ``ablation`` both couplings are run; otherwise only ``settings.coupling``.
    ``identify`` (default: when ``settings`` hold no identified model)
    identifies the struts' models on the recording first, once for every row.

    The accuracy is computed when the recording has a reference; the first
    ``settings.warmup_s`` seconds are left out of it. The recording's
    pre-pass (``before``, computed here when not given) serves identification
    and every row: it does not depend on the strut models or the coupling.
    """
    settings = EstimatorSettings() if settings is None else settings
    if solver is None:
        solver = ForwardSolver.from_model(hexapod.model, home=hexapod.geometry.home_pose)
    identify = identify if identify is not None else not settings.identified
    if before is None:
        # Checked once here; the passes below are given the pre-pass and do not check again.
        check_recording(settings, hexapod.geometry, recording)
        if identify or settings.faults is not None:
            before = prepass(hexapod, recording, settings, solver)
    identification = None
    if identify:
        identification = identify_machine(hexapod, recording, settings, solver=solver,
                                          progress=progress, before=before)
        settings = identification.settings
    if ablation:
        variants = [(True, ""), (False, ", no coupling")]
    else:
        variants = [(settings.coupling, "" if settings.coupling else ", no coupling")]
    trajectories: dict[str, EstimatedTrajectory] = {}
    for coupling, suffix in variants:
        estimator = PoseEstimator(hexapod, settings.with_changes(coupling=coupling),
                                  solver=solver)
        causal, smoothed = run_recording(estimator, recording, smooth=smooth, progress=progress,
                                         identify=False, before=before)
        trajectories[f"fused, causal{suffix}"] = causal
        if smoothed is not None:
            trajectories[f"fused, smoothed{suffix}"] = smoothed
    encoder = encoder_only_poses(hexapod, recording, solver)
    skip = int(np.searchsorted(recording.t - recording.t[0], settings.warmup_s))
    table: dict[str, Accuracy] = {}
    if recording.reference is not None:
        if skip >= len(recording):
            raise DataError(f"{recording.source}: {len(recording)} samples, all in the warm-up")
        table[ROWS[0]] = accuracy(encoder, recording.reference, skip=skip)
        for name in ROWS[1:]:
            if name in trajectories:
                traj = trajectories[name]
                table[name] = accuracy(traj.poses, recording.reference, traj.covariances,
                                       skip=skip)
    return Evaluation(encoder, trajectories, table, skip, identification)


__all__ = ["ROWS", "Evaluation", "encoder_only_poses", "evaluate"]
