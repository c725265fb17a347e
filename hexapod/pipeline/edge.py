"""The edge of a whole recording: every sample checked and converted at once.

:meth:`PoseEstimator.sample` checks and converts one sample of a stream;
:func:`recording_samples` does the same for every sample of a recording in a
few array operations, with the same errors and the same flag bits (units,
saturation, time steps, gaps, warm-up, and the pre-pass's sensor faults).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from estimation.errors import DataError
from hexapod.edge_rules import classify_steps, step_key
from hexapod.io.recording import Recording
from hexapod.io.results import PoseFlag
from hexapod.pipeline.kernels.context import Sample
from hexapod.pipeline.results import strut_flags_rows

if TYPE_CHECKING:
    from hexapod.pipeline.streaming import StreamingEstimator


@dataclass(frozen=True)
class RecordingSamples:
    """Every sample of a recording checked and converted, as :meth:`PoseEstimator.sample` does one.

    ``t`` ``(N,)`` [s], ``encoders`` and ``accels`` ``(N, 6)`` [m, m/s²],
    ``accel_ok`` and ``saturated`` ``(N, 6)``, ``restart`` ``(N,)`` (the first
    sample and every gap), ``flags`` ``(N,)`` the bits decided before the
    filters, ``step_keys`` ``(N,)`` each step's length as its model is keyed
    (:func:`hexapod.edge_rules.step_key`; 0 for the first sample).
    """

    t: np.ndarray
    encoders: np.ndarray
    accels: np.ndarray
    accel_ok: np.ndarray
    saturated: np.ndarray
    restart: np.ndarray
    flags: np.ndarray
    step_keys: np.ndarray

    def sample(self, k: int) -> Sample:
        """Sample ``k`` as the numpy step takes it."""
        return Sample(float(self.t[k]), self.encoders[k], self.accels[k], self.accel_ok[k],
                      self.saturated[k], bool(self.restart[k]), int(self.flags[k]))


def _finite(name: str, values: np.ndarray, unit: str) -> None:
    bad = ~np.isfinite(values)
    if bad.any():
        k, i = np.argwhere(bad)[0]
        raise DataError(f"{name}[{i}] (leg {i + 1}): {values[k, i]} sample; expected finite {unit}")


def recording_samples(estimator: StreamingEstimator, recording: Recording,
                      sensor_faulty: np.ndarray | None = None,
                      accel_faulty: np.ndarray | None = None) -> RecordingSamples:
    """The edge of every sample of ``recording`` (its encoders corrected already).

    ``sensor_faulty`` and ``accel_faulty`` ``(N, 6)``: the pre-pass's faults
    (``SENSOR_FAULT`` flags; an accelerometer left out).

    Raises
    ------
    DataError
        As :meth:`PoseEstimator.sample` would at the first bad sample.
    """
    settings, dt = estimator.settings, estimator.dt
    t = np.asarray(recording.t, dtype=float)
    if not np.isfinite(t).all():
        raise DataError(f"t: {t[~np.isfinite(t)][0]!r}; expected a finite time in s")
    _finite("encoders", recording.encoders, "m")
    _finite("accels", recording.accels, settings.accel_units)
    if recording.temperatures is not None:
        _finite("temperatures", recording.temperatures, "degC")
    steps = np.diff(t)
    # The time rules of the reader and of the streaming step (hexapod.edge_rules).
    refused, gap, irregular = classify_steps(steps, dt, settings.time_rules)
    if refused.any():
        k = int(np.flatnonzero(refused)[0])
        raise DataError(f"t: {float(t[k + 1])!r} s after {float(t[k])!r} s; expected a time "
                        "after the last sample's (strictly increasing)")
    accels, saturated = estimator.accelerations(recording.accels, recording.temperatures)
    n = len(t)
    flags = np.full(n, settings.no_model_flags, dtype=np.int64)
    restart = np.zeros(n, dtype=bool)
    restart[0] = True
    restart[1:] |= gap
    flags[1:] |= np.where(irregular, int(PoseFlag.TIME_IRREGULAR), 0)
    flags |= np.where(t - t[0] < settings.warmup_s, int(PoseFlag.WARMUP), 0)
    accel_ok = ~saturated
    if sensor_faulty is not None:
        flags |= strut_flags_rows(sensor_faulty, PoseFlag.SENSOR_FAULT)
    if accel_faulty is not None:
        accel_ok &= ~accel_faulty
    step_keys = np.zeros(n)
    step_keys[1:] = step_key(steps)
    return RecordingSamples(t, np.asarray(recording.encoders, dtype=float), accels, accel_ok,
                            saturated, restart, flags, step_keys)


__all__ = ["RecordingSamples", "recording_samples"]
