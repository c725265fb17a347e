"""The recording passes' protocol of the estimator holds what the estimator has."""

from __future__ import annotations

from hexapod.encoder_corrections import EncoderCorrections
from hexapod.model import Hexapod
from hexapod.pipeline import EstimatorSettings, EstimatorState, PoseEstimator
from hexapod.pipeline.kernels.context import StepContext
from hexapod.pipeline.monitor import ModelMonitor
from hexapod.pipeline.streaming import StreamingEstimator
from kinematics.forward import ForwardSolver


def test_the_pose_estimator_is_a_streaming_estimator(hexapod: Hexapod, solver: ForwardSolver,
                                                      told: EstimatorSettings) -> None:
    estimator = PoseEstimator(hexapod, told, solver=solver)
    # isinstance checks that every member is there; the attributes' types are checked below.
    assert isinstance(estimator, StreamingEstimator)
    kinds = {"hexapod": Hexapod, "settings": EstimatorSettings, "corrections": EncoderCorrections,
             "solver": ForwardSolver, "dt": float, "context": StepContext,
             "state": EstimatorState, "monitor": ModelMonitor}
    assert set(kinds) == set(StreamingEstimator.__annotations__)
    for name, kind in kinds.items():
        assert isinstance(getattr(estimator, name), kind), name
