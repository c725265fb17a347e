"""What the recording passes use of the streaming estimator: a protocol, not an import.

:meth:`PoseEstimator.run <hexapod.pipeline.estimator.PoseEstimator.run>` runs a
recording through :mod:`~hexapod.pipeline.edge` (every sample at the edge),
:mod:`~hexapod.pipeline.causal` (the filters, scanned) and
:mod:`~hexapod.pipeline.batch` (the whole run, smoothed); they take the
estimator as an argument. They know it by :class:`StreamingEstimator`, so the
estimator imports them and none of them imports the estimator back: the
module graph stays free of cycles. The protocol also lists, in one place,
what a pass may read (the description, the context, the state) and the few
calls by which it changes the estimator (``set_model``, ``set_dt``,
``reset``, ``filter_sample``).
"""

from __future__ import annotations

import os
from typing import TYPE_CHECKING, Protocol, runtime_checkable

import numpy as np

if TYPE_CHECKING:
    from hexapod.config import Config
    from hexapod.encoder_corrections import EncoderCorrections
    from hexapod.model import Hexapod
    from hexapod.pipeline.identify import MachineIdentification
    from hexapod.pipeline.kernels.context import Sample, StepContext
    from hexapod.pipeline.kernels.scan import CompiledScan
    from hexapod.pipeline.monitor import ModelMonitor
    from hexapod.pipeline.results import PoseEstimate
    from hexapod.pipeline.settings import EstimatorSettings
    from hexapod.pipeline.state import EstimatorState
    from kinematics.forward import ForwardSolver

__all__ = ["StreamingEstimator"]


@runtime_checkable
class StreamingEstimator(Protocol):
    """The estimator as a recording pass sees it (:class:`~hexapod.pipeline.PoseEstimator` is one)."""

    hexapod: Hexapod
    settings: EstimatorSettings
    corrections: EncoderCorrections
    solver: ForwardSolver
    dt: float
    context: StepContext
    state: EstimatorState
    monitor: ModelMonitor

    def set_dt(self, dt: float) -> None:
        """Set the nominal sample period [s] and reset."""

    def set_model(self, model: MachineIdentification | Config | str | os.PathLike[str]) -> None:
        """Run the struts' identified models from now on."""

    def reset(self) -> None:
        """Forget the state."""

    def accelerations(self, accels: np.ndarray, temperatures: np.ndarray | None
                      ) -> tuple[np.ndarray, np.ndarray]:
        """Readings ``(..., 6)`` in m/s², temperature-compensated, and the saturation mask."""

    def filter_sample(self, sample: Sample) -> PoseEstimate:
        """The filters' and the monitor's estimate of one checked sample, before the guard."""

    def batch_scan(self, *, history: bool = False, mode: str | None = None
                   ) -> CompiledScan | None:
        """The compiled scan of a recording, or None."""
