"""The six-strut pose-estimation pipeline: strut filters -> FK -> TCP pose and covariance.

``settings`` (the description, from the model file), ``state`` (what changes
per sample), ``kernels`` (the numpy and the compiled step), ``estimator``
(:class:`PoseEstimator`: a description, a state and a kernel), ``results``,
``batch`` (a recording and its smoother), ``identify`` (the struts' models
from data), ``evaluation`` and ``accuracy`` (against a reference).
"""

from hexapod.pipeline.accuracy import (
    Accuracy,
    accuracy,
    format_table,
    nees,
    nees_interval,
    pose_errors,
)
from hexapod.pipeline.batch import run_recording, tcp_covariance
from hexapod.pipeline.estimator import PoseEstimator
from hexapod.pipeline.evaluation import ROWS, Evaluation, encoder_only_poses, evaluate
from hexapod.pipeline.identify import MachineIdentification, identify_machine
from hexapod.pipeline.kernels.context import NEAR_SINGULAR_CONDITION
from hexapod.pipeline.results import EstimatedTrajectory, PoseEstimate, PoseFlag
from hexapod.pipeline.settings import ACCEL_UNITS, CONSERVATIVE, EstimatorSettings
from hexapod.pipeline.state import EstimatorState

__all__ = [
    "ACCEL_UNITS",
    "CONSERVATIVE",
    "NEAR_SINGULAR_CONDITION",
    "ROWS",
    "Accuracy",
    "EstimatedTrajectory",
    "EstimatorSettings",
    "EstimatorState",
    "Evaluation",
    "MachineIdentification",
    "PoseEstimate",
    "PoseEstimator",
    "PoseFlag",
    "accuracy",
    "encoder_only_poses",
    "evaluate",
    "format_table",
    "identify_machine",
    "nees",
    "nees_interval",
    "pose_errors",
    "run_recording",
    "tcp_covariance",
]
