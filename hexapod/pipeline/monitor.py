"""The six struts' model-consistency monitor, as the estimator runs it after its steps.

Each strut's innovations are watched by :func:`estimation.consistency.monitor.monitor_step`
(windowed NIS against its χ² bound, widened for coloured innovations). While
a strut's model is inconsistent with its data the monitor raises
``MODEL_MISMATCH`` on it, de-weights its accelerometer (a factor ``f`` on
``r_accel``, which grows while the mismatch lasts and relaxes after), moves
its fused length toward its encoder (keeping ``1/f`` of the model's
correction, :func:`~hexapod.pipeline.kernels.numpy_step.lean_on_encoder`), and
stops the gate from rejecting its encoder more than a few samples in a row:
a wrong model degrades toward the encoder and says so, it never runs away.

The monitor judges every :data:`MONITOR_PERIOD_S` (one sample in twenty at
1 kHz): its window is 0.25 s, so 12 judgements per window keep its
statistics, and its cost (~50 µs a call) stays a few µs per sample. The
innovations' variances it is fed are the nominal ones (``r_accel`` not
inflated): judged against its own inflation it would talk itself out of the
mismatch.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from estimation.consistency.monitor import monitor_init, monitor_run, monitor_step
from hexapod.io.results import PoseFlag
from hexapod.pipeline.results import PoseEstimate, strut_flags
from hexapod.pipeline.settings import EstimatorSettings
from hexapod.pipeline.state import EstimatorState

#: Time between two judgements of the monitor [s].
MONITOR_PERIOD_S = 0.02


def _nominal(state: EstimatorState, variances: np.ndarray) -> np.ndarray:
    """Innovation variances ``(..., 6, 2)`` without the monitor's own inflation of ``r_accel``
    (a full filter's; the steady gains never inflate it)."""
    S = variances.copy()
    if state.model is not None and state.model.K is None:
        S[..., 1] -= (state.r_accel_factor - 1.0) * state.model.R[:, 1, 1]
    return S


class ModelMonitor:
    """Watches each strut's innovations; de-weights its accelerometer when the model is wrong.

    Parameters
    ----------
    settings
        The estimator's settings (``settings.monitor`` tunes the monitor).
    dt
        Nominal sample period [s].
    """

    def __init__(self, settings: EstimatorSettings, dt: float) -> None:
        self.settings = settings
        self.every = max(1, round(MONITOR_PERIOD_S / dt))
        self.period = self.every * dt
        self.enabled = settings.monitor is not None and self.period < settings.monitor.window_s

    def reset(self, state: EstimatorState) -> None:
        """Start watching afresh: the monitor of a new stream's fresh ``state``."""
        state.monitor = monitor_init(self.settings.monitor, self.period, (6,)) \
            if self.enabled else None

    def observe(self, state: EstimatorState, estimate: PoseEstimate) -> PoseEstimate:
        """Judge the step just taken (every :attr:`every` samples); return the estimate flagged."""
        self.judge(state, state.k)
        if state.mismatch_any:
            return replace(estimate, flags=estimate.flags | strut_flags(state.mismatch,
                                                                        PoseFlag.MODEL_MISMATCH))
        return estimate

    def judge_run(self, state: EstimatorState, innovations: np.ndarray,
                  variances: np.ndarray) -> int:
        """Judge consecutive judged samples of a scan at once; stop at the first mismatch.

        ``innovations``, ``variances`` ``(J, 6, 2)``: those of the ``J`` samples
        a stream would judge, each channel used, ``state`` free of mismatch
        (what :class:`~hexapod.pipeline.kernels.scan.CompiledScan` takes).
        Returns the index of the first judgement that raised a mismatch
        (``state`` judged through it, as :meth:`judge` would), or ``J``.
        """
        if state.monitor is None or state.model is None:
            return len(innovations)
        S = _nominal(state, variances)
        state.monitor, first = monitor_run(self.settings.monitor, state.monitor,
                                           innovations * innovations / S, innovations, S)
        if first < len(innovations):
            state.innovations, state.innovation_variances = innovations[first], variances[first]
            self.judge(state, 0)
        return first

    def judge(self, state: EstimatorState, k: int) -> None:
        """Judge ``state``'s last innovations if the ``k``-th sample is one the monitor judges."""
        if state.monitor is not None and k % self.every == 0 and state.model is not None:
            y, S_nominal = state.innovations, _nominal(state, state.innovation_variances)
            nis = np.where(state.used, y * y / S_nominal, np.nan)
            state.monitor, mismatch, factor, no_gate = monitor_step(
                self.settings.monitor, state.monitor, nis, np.where(state.used, y, np.nan),
                S_nominal, encoder_gate_wanted=state.rejections > 0)
            state.mismatch, state.r_accel_factor = mismatch, factor
            state.mismatch_any = bool(mismatch.any())
            state.encoder_gate = ~no_gate


__all__ = ["MONITOR_PERIOD_S", "ModelMonitor"]
