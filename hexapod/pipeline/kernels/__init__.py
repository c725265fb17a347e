"""The estimator's step, twice: numpy (every case) and compiled (the common case, same numbers).

Both have the signature ``(context, state, sample) -> (state, estimate)``;
the compiled one returns None, leaving the state untouched, where the numpy
one must decide.
"""

from hexapod.pipeline.kernels.compiled_step import CompiledStep, build_compiled_step, compiled_step
from hexapod.pipeline.kernels.context import (
    NEAR_SINGULAR_CONDITION,
    PoseKinematics,
    Sample,
    StepContext,
    pose_kinematics,
)
from hexapod.pipeline.kernels.numpy_step import numpy_step

__all__ = [
    "NEAR_SINGULAR_CONDITION",
    "CompiledStep",
    "PoseKinematics",
    "Sample",
    "StepContext",
    "build_compiled_step",
    "compiled_step",
    "numpy_step",
    "pose_kinematics",
]
