"""The six struts' model-consistency monitor, as the estimator runs it after each step.

Placeholder until the windowed-NIS monitor of :mod:`estimation.consistency`
is wired in: it observes nothing and flags nothing.
"""

from __future__ import annotations

from hexapod.pipeline.results import PoseEstimate
from hexapod.pipeline.settings import EstimatorSettings
from hexapod.pipeline.state import EstimatorState


class ModelMonitor:
    """Watches each strut's innovations and de-weights its accelerometer when the model is wrong."""

    def __init__(self, settings: EstimatorSettings, dt: float) -> None:
        self.settings = settings
        self.dt = dt

    def reset(self, state: EstimatorState) -> None:
        """Start watching afresh (a new stream)."""
        state.monitor = None

    def observe(self, state: EstimatorState, estimate: PoseEstimate) -> PoseEstimate:
        """Update the monitor with the step just taken; return the estimate with its flags."""
        return estimate


__all__ = ["ModelMonitor"]
