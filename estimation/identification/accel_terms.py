"""Accelerometer terms the identification reports: bias, noise and scale factor.

The bias and the white-noise variance come from the first rest, where the
strut stands still and the sensor shows only its bias and noise. The scale
factor is the regression slope of the accelerometer on the encoder-derived
acceleration in the band where the encoder is good and the strut rigid:
well below the mode, where the transmissibility is 1 within ``(f/f_mode)²``.
"""

from __future__ import annotations

import numpy as np
from scipy import signal

from estimation.identification.result import ParameterEstimate

__all__ = ["rest_noise", "scale_factor"]


def rest_noise(accel_rest: np.ndarray) -> tuple[ParameterEstimate, float, float]:
    """Bias estimate, noise variance [(m/s²)²] and its std from accelerometer samples at rest.

    The bias std counts the samples as independent; the sensor's coloured noise
    makes the true one larger, which the note says.
    """
    n = accel_rest.size
    bias = float(np.mean(accel_rest))
    var = float(np.var(accel_rest - np.polyval(np.polyfit(np.arange(n), accel_rest, 1),
                                               np.arange(n))))
    est = ParameterEstimate(bias, float(np.sqrt(var / n)), True,
                            f"mean of the first rest ({n} samples)")
    return est, var, var * float(np.sqrt(2.0 / n))


def scale_factor(acc_encoder: np.ndarray, accel: np.ndarray, moving: np.ndarray, dt: float,
                 *, mode_frequency_hz: float) -> ParameterEstimate:
    """Scale factor [-] (1 = nominal) of ``accel`` against ``acc_encoder`` ``(N,)`` [m/s²].

    Both are low-passed (zero phase) to a fifth of the mode frequency (at most
    20 Hz, where the rigid-body motion dominates); the slope is fitted over the
    ``moving`` samples. Its std counts one independent sample per
    ``1 / (2 f_c)`` seconds of the low-passed signal.
    """
    fc = min(0.2 * mode_frequency_hz, 20.0, 0.2 / dt)
    n_moving = int(np.count_nonzero(moving))
    if n_moving < 10:
        return ParameterEstimate(1.0, np.inf, False, "no motion: scale factor not observable")
    sos = signal.butter(4, fc, fs=1.0 / dt, output="sos")
    x = signal.sosfiltfilt(sos, acc_encoder)[moving]
    y = signal.sosfiltfilt(sos, accel)[moving]
    x, y = x - x.mean(), y - y.mean()
    sxx = float(x @ x)
    if sxx <= 0.0:
        return ParameterEstimate(1.0, np.inf, False, "no acceleration: scale factor not observable")
    slope = float(x @ y) / sxx
    resid = y - slope * x
    n_eff = max(n_moving * 2 * fc * dt, 2.0)
    std = float(np.sqrt(resid @ resid / sxx * n_moving / n_eff / max(n_eff - 1, 1.0)))
    ok = std < 0.05
    note = f"regression below {fc:.3g} Hz over {n_moving} moving samples"
    return ParameterEstimate(slope, std, ok, note if ok else note + " (too little motion)")
