"""Non-parametric start: the measured frequency response of the structural mode.

The strut end is base-excited by the nut, which the encoder follows, so the
accelerometer's response to the encoder-derived acceleration is the mode's
transmissibility

    H(s) = (ω² + 2ζω s) / (s² + 2ζω s + ω²),

unity well below the mode, a peak of about ``1 / (2ζ)`` at ``ω``. It is
estimated as ``H1 = P_xy / P_xx`` (Welch cross- and auto-spectra) with its
coherence; the peak of ``|H|`` and its half-power width give a first
frequency and damping, which the likelihood fit refines.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import signal

from estimation.errors import DataError

__all__ = [
    "FrequencyResponse",
    "ModeGuess",
    "encoder_acceleration",
    "measure_frf",
    "mode_guess",
    "transmissibility",
]


@dataclass(frozen=True)
class FrequencyResponse:
    """Measured and fitted accelerometer / encoder-acceleration response.

    Attributes
    ----------
    freq_hz
        ``(F,)`` frequencies [Hz].
    measured
        ``(F,)`` complex ``H1`` estimate [-].
    coherence
        ``(F,)`` magnitude-squared coherence [0, 1].
    fitted
        ``(F,)`` complex response of the identified mode (:func:`transmissibility`).
    """

    freq_hz: np.ndarray
    measured: np.ndarray
    coherence: np.ndarray
    fitted: np.ndarray


@dataclass(frozen=True)
class ModeGuess:
    """Peak-picked mode: ``frequency_hz`` [Hz], ``damping`` [-], and the mean
    ``coherence`` over its half-power band (0 when no peak was found)."""

    frequency_hz: float
    damping: float
    coherence: float


def transmissibility(freq_hz: np.ndarray, frequency_hz: float, damping: float) -> np.ndarray:
    """Base-excitation response ``(ω² + 2ζω s) / (s² + 2ζω s + ω²)`` at ``s = 2πi f`` ``(F,)``."""
    s = 2j * np.pi * np.asarray(freq_hz, dtype=float)
    w = 2 * np.pi * frequency_hz
    c = 2 * damping * w
    return (w * w + c * s) / (s * s + c * s + w * w)


def sensor_response(freq_hz: np.ndarray, bandwidth_hz: float, order: int) -> np.ndarray:
    """The accelerometer's own Butterworth low-pass at ``freq_hz`` ``(F,)`` (1 for ``bandwidth_hz`` 0)."""
    freq_hz = np.asarray(freq_hz, dtype=float)
    if bandwidth_hz <= 0:
        return np.ones(freq_hz.shape, dtype=complex)
    b, a = signal.butter(order, 2 * np.pi * bandwidth_hz, analog=True)
    return signal.freqs(b, a, 2 * np.pi * freq_hz)[1]


def encoder_acceleration(encoder_m: np.ndarray, dt: float, *, cutoff_hz: float | None = None
                         ) -> np.ndarray:
    """Second derivative of the encoder [m/s²] ``(N,)``, zero-phase low-passed.

    The quantisation step becomes white noise rising as ``f²`` once
    differentiated twice; ``cutoff_hz`` (default 0.4 × the sample rate)
    removes the part above any mode the recording can resolve.
    """
    fs = 1.0 / dt
    cutoff = 0.4 * fs if cutoff_hz is None else cutoff_hz
    acc = np.gradient(np.gradient(encoder_m, dt), dt)
    sos = signal.butter(4, cutoff, fs=fs, output="sos")
    return signal.sosfiltfilt(sos, acc)


def measure_frf(acc_encoder: np.ndarray, accel: np.ndarray, dt: float, *,
                segment_s: float = 1.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``H1`` from ``acc_encoder`` to ``accel`` (both ``(N,)`` m/s²) and its coherence.

    Returns ``(freq_hz, H, coherence)``, each ``(F,)``; Welch segments of
    ``segment_s`` seconds (Hann, half overlap), linear trends removed.

    Raises
    ------
    DataError
        Fewer samples than one segment.
    """
    fs = 1.0 / dt
    nperseg = round(segment_s * fs)
    if acc_encoder.size < nperseg:
        raise DataError(f"recording: {acc_encoder.size} samples; expected >= {nperseg} "
                        f"({segment_s} s) for the frequency response")
    kw = {"fs": fs, "nperseg": nperseg, "detrend": "linear"}
    f, p_xx = signal.welch(acc_encoder, **kw)
    _, p_yy = signal.welch(accel, **kw)
    _, p_xy = signal.csd(acc_encoder, accel, **kw)
    tiny = np.finfo(float).tiny
    H = p_xy / np.maximum(p_xx, tiny)
    coherence = np.abs(p_xy) ** 2 / np.maximum(p_xx * p_yy, tiny)
    return f, H, coherence


def mode_guess(freq_hz: np.ndarray, H: np.ndarray, coherence: np.ndarray, *,
               band_hz: tuple[float, float], min_coherence: float = 0.3) -> ModeGuess:
    """Peak of ``|H|`` among coherent bins of ``band_hz`` and its half-power damping.

    Bins whose coherence is below ``min_coherence`` do not count; with none
    left the guess is the band's geometric centre with coherence 0 (the
    caller then relies on its frequency scan).
    """
    lo, hi = band_hz
    ok = (freq_hz >= lo) & (freq_hz <= hi) & (coherence >= min_coherence) & np.isfinite(H)
    if not ok.any():
        return ModeGuess(float(np.sqrt(lo * hi)), 0.05, 0.0)
    mag = np.where(ok, np.abs(H), 0.0)
    k = int(np.argmax(mag))
    peak = mag[k]
    # Half-power points: where |H| falls to peak / √2 on each side.
    half = peak / np.sqrt(2.0)
    left, right = k, k
    while left > 0 and mag[left - 1] >= half:
        left -= 1
    while right + 1 < mag.size and mag[right + 1] >= half:
        right += 1
    df = freq_hz[1] - freq_hz[0]
    width = max(freq_hz[right] - freq_hz[left] + df, df)
    f0 = float(freq_hz[k])
    damping_width = width / (2 * f0)
    # |H| at resonance is about 1 / (2ζ); take the narrower of the two, the width
    # being bounded below by the frequency resolution.
    damping_peak = 1.0 / (2 * peak) if peak > 1.0 else 0.3
    damping = float(np.clip(min(damping_width, damping_peak), 0.003, 0.3))
    band = (freq_hz >= f0 * (1 - damping)) & (freq_hz <= f0 * (1 + damping))
    coh = float(np.mean(coherence[band | (np.arange(freq_hz.size) == k)]))
    return ModeGuess(f0, damping, coh)
