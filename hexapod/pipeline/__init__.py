"""The six-strut pose-estimation pipeline: strut filters -> FK -> TCP pose and covariance."""

from hexapod.pipeline.accuracy import (
    Accuracy,
    accuracy,
    format_table,
    nees,
    nees_interval,
    pose_errors,
)
from hexapod.pipeline.estimator import (
    EstimatedTrajectory,
    PoseEstimate,
    PoseEstimator,
    tcp_covariance,
)
from hexapod.pipeline.evaluation import ROWS, Evaluation, encoder_only_poses, evaluate
from hexapod.pipeline.settings import ACCEL_UNITS, EstimatorSettings
from kinematics.strut_motion import (
    GRAVITY_BASE,
    anchor_motion,
    axial_specific_force,
    coupling_from_lengths,
    coupling_from_rates,
    strut_rates,
    transverse_specific_force,
)

__all__ = [
    "ACCEL_UNITS",
    "GRAVITY_BASE",
    "ROWS",
    "Accuracy",
    "EstimatedTrajectory",
    "EstimatorSettings",
    "Evaluation",
    "PoseEstimate",
    "PoseEstimator",
    "accuracy",
    "anchor_motion",
    "axial_specific_force",
    "coupling_from_lengths",
    "coupling_from_rates",
    "encoder_only_poses",
    "evaluate",
    "format_table",
    "nees",
    "nees_interval",
    "pose_errors",
    "strut_rates",
    "tcp_covariance",
    "transverse_specific_force",
]
