"""Batch detection of a strut's sensor faults, with the decision rules shared by streaming.

Per sample ``k`` and strut, from trailing windows ending at ``k`` (so the
decision is causal and :class:`~estimation.faults.FaultMonitor` repeats it):

* ``ACCEL_DROPOUT``: the sample is NaN, or ends a run of at least
  ``dropout_run_s`` of exact 0.0 (a DAQ that returns zeros) or rail values
  (within one ADC step of the range).
* ``ACCEL_STUCK``: over ``stuck_window_s`` without dropouts, one ADC code
  only or a std below ``stuck_noise_fraction`` × the data-sheet floor.
* ``ACCEL_NOISE``: over ``window_s`` while the encoder-derived
  acceleration stays below the motion threshold, the median over frequency bins
  above ``band_hz`` of the (Hann, detrended) periodogram divided by the
  data-sheet density above ``noise_factor²`` × its healthy value ln 2 (the
  median of a χ²₂/2 bin): a ringing mode fills a few bins only.
* ``ACCEL_SIGN_FLIP`` / ``ACCEL_SCALE``: over ``window_s`` while the strut
  moves enough, the least-squares gain (with intercept: the bias) of the
  low-passed accelerometer on the low-passed second derivative of the
  encoder, against ``-sign_gain`` and ``1 ± scale_tolerance``.
* ``ENCODER_JUMP``: ``|Δ²x|`` above what the accelerometer's range allows
  in one step squared plus ``jump_counts`` counts.
* ``ENCODER_SLIP``, ``ENCODER_STUCK``, ``ENCODER_NOISE``, ``ENCODER_LAG`` and
  ``ACCEL_DELAY``: the encoder against the accelerometer
  (:mod:`estimation.faults.encoder_tests`).

The window tests decide at every ``n_decide``-th sample (``decide_every_s``),
the per-sample tests at every sample.

A window that cannot judge (start of the record, a dropout inside, no
motion for the gain tests, motion for the noise test) keeps the previous
decision of that test: a fault stays flagged until a window shows the
sensor healthy again.

The caller removes gravity and centripetal terms from the accelerometer; a
constant bias may remain. Arrays may carry leading strut axes ``(..., N)``:
everything is vectorised over them.
"""

from __future__ import annotations

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view
from numpy.typing import ArrayLike
from scipy import signal

from estimation.errors import DataError
from estimation.faults.encoder_tests import (
    ENCODER_WINDOW_KINDS,
    acc_change,
    decide_encoder,
    encoder_excess,
    slip_mask,
)
from estimation.faults.spec import FaultReport, FaultSpec, FaultThresholds, SensorFault, fault_thresholds
from estimation.sensors.accelerometer import AccelerometerSpec
from estimation.sensors.encoder import EncoderSpec
from estimation.sensors.validation import as_time, sample_period

__all__ = ["detect_faults"]

#: Tests decided on windows, in the order of the decision arrays.
WINDOW_KINDS = (SensorFault.ACCEL_STUCK, SensorFault.ACCEL_NOISE, SensorFault.ACCEL_SIGN_FLIP,
                SensorFault.ACCEL_SCALE, *ENCODER_WINDOW_KINDS)
_CHUNK = 512


def lowpass_sos(thr: FaultThresholds) -> np.ndarray:
    """Second-order Butterworth at ``band_hz`` (capped below Nyquist) as SOS."""
    fs = 1.0 / thr.dt
    return signal.butter(2, min(thr.band_hz, 0.45 * fs), fs=fs, output="sos")


def lowpass_zi(sos: np.ndarray, x0: np.ndarray) -> np.ndarray:
    """Filter state ``(sections, ..., 2)`` in steady state at the first value ``x0`` ``(...)``.

    A sensor powered before the record shows no switch-on transient.
    """
    z0 = signal.sosfilt_zi(sos)
    x0 = np.asarray(x0, dtype=float)
    return z0.reshape(z0.shape[0], *([1] * x0.ndim), 2) * x0[None, ..., None]


def dead_value(acc: np.ndarray, thr: FaultThresholds) -> np.ndarray:
    """Per-sample exact zero or rail value (a dropout when it lasts ``n_dropout``)."""
    with np.errstate(invalid="ignore"):
        return (acc == 0.0) | (np.abs(acc) >= thr.rail_m_s2)


def _noise_ratio(acc: np.ndarray, psd: np.ndarray, dt: float) -> np.ndarray:
    # Median over the test bins of periodogram / data-sheet density, windows (..., W).
    n = acc.shape[-1]
    x = np.arange(n) - 0.5 * (n - 1)
    slope = (acc @ x) / (x @ x)
    resid = acc - acc.mean(axis=-1, keepdims=True) - slope[..., None] * x
    w = np.hanning(n)
    spec = np.abs(np.fft.rfft(resid * w, axis=-1)) ** 2 * (2 * dt / (w @ w))
    keep = np.isfinite(psd)
    return np.median(spec[..., keep] / psd[keep], axis=-1)


def decide(thr: FaultThresholds, acc: np.ndarray, drop: np.ndarray, a_lp: np.ndarray,
           e_lp: np.ndarray, enc: np.ndarray, excess: np.ndarray) -> np.ndarray:
    """Decisions ``(..., 8)`` (-1 undecided, 0 good, 1 fault) of :data:`WINDOW_KINDS`.

    Inputs are trailing windows ``(..., W)`` of the held accelerometer, the
    dropout mask, the two low-passed accelerations, the held encoder and its
    :func:`~estimation.faults.encoder_tests.encoder_excess`;
    the stuck tests use the last ``n_stuck`` samples.
    """
    out = np.full((*acc.shape[:-1], len(WINDOW_KINDS)), -1, dtype=np.int8)
    s_acc, s_drop = acc[..., -thr.n_stuck:], drop[..., -thr.n_stuck:]
    clean_s = ~s_drop.any(axis=-1)
    stuck = (np.ptp(s_acc, axis=-1) < 0.5 * thr.lsb_m_s2) | (np.std(s_acc, axis=-1) < thr.stuck_std_m_s2)
    out[..., 0] = np.where(clean_s, stuck, -1)
    clean = ~drop.any(axis=-1) & (out[..., 0] != 1)
    e_c = e_lp - np.mean(e_lp, axis=-1, keepdims=True)
    a_c = a_lp - np.mean(a_lp, axis=-1, keepdims=True)
    var = np.mean(e_c * e_c, axis=-1)
    moving = clean & (var > thr.motion_std_m_s2**2)
    # Noise only while still: a move drives the mode through the screw's lead
    # error and the backlash, broadband signal the data sheet knows nothing of.
    still = clean & (np.max(np.abs(e_lp), axis=-1) <= thr.motion_std_m_s2)
    noisy = np.zeros(still.shape, dtype=bool)
    if still.any():  # (the periodogram only where the test judges: most of a run moves)
        noisy[still] = _noise_ratio(acc[still], thr.noise_psd, thr.dt) > thr.noise_ratio
    out[..., 1] = np.where(still, noisy, -1)
    gain = np.mean(a_c * e_c, axis=-1) / np.where(moving, var, 1.0)
    flip = gain < -thr.sign_gain
    with np.errstate(divide="ignore", invalid="ignore"):
        scale = ~flip & ~(np.abs(np.log(np.abs(gain))) <= thr.scale_log)
    out[..., 2] = np.where(moving, flip, -1)
    out[..., 3] = np.where(moving, scale, -1)
    # (a noisy accelerometer's own motion is no evidence against the encoder)
    out[..., 4:] = decide_encoder(thr, enc, a_lp, e_lp, excess, clean & (out[..., 1] != 1))
    return out


def latch(decisions: np.ndarray, previous: np.ndarray) -> np.ndarray:
    """Hold the last decided value along the time axis ``-2`` of ``(..., K, 8)``.

    ``previous`` ``(..., 8)`` is the decision held before the first row.
    """
    K = decisions.shape[-2]
    idx = np.arange(K)[:, None]
    last = np.maximum.accumulate(np.where(decisions >= 0, idx, -1), axis=-2)
    held = np.take_along_axis(decisions, np.maximum(last, 0), axis=-2)
    return np.where(last >= 0, held, previous[..., None, :]).astype(bool)


#: ``last_bad`` before any accelerometer fault (far enough back for any window).
NEVER = -(1 << 40)


def latch_rows(thr: FaultThresholds, decisions: np.ndarray, previous: np.ndarray,
               drop: np.ndarray, rows: np.ndarray, last_bad: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray]:
    """:func:`latch` of the decisions ``(..., K, 8)`` of samples ``rows`` ``(K,)``.

    An encoder is not found stuck within ``n_window`` samples of an accelerometer
    fault of its own (latched ``ACCEL_STUCK`` or ``ACCEL_NOISE``, or a dropout ``drop``
    ``(..., K)``): the
    low-pass rings on after a faulty accelerometer, and that motion is not the
    strut's. ``last_bad`` ``(...)``: the last such sample before ``rows``.
    Returns the held decisions and the new ``last_bad``.
    """
    accel = latch(decisions[..., :4], previous[..., :4])
    # The accelerometer's own faults (flat, noisy) only: a sign or scale fault is a
    # comparison with the encoder, which the encoder's own fault may have failed.
    bad = accel[..., 0] | accel[..., 1] | drop
    last = np.maximum(np.maximum.accumulate(np.where(bad, rows, NEVER), axis=-1),
                      last_bad[..., None])
    stuck = decisions[..., 4]
    stuck = np.where((rows - last <= thr.n_window) & (stuck == 1), -1, stuck)
    encoder = latch(np.concatenate([stuck[..., None], decisions[..., 5:]], axis=-1),
                    previous[..., 4:])
    return np.concatenate([accel, encoder], axis=-1), last[..., -1]


def bits_of(drop: np.ndarray, jump: np.ndarray, slip: np.ndarray, held: np.ndarray
            ) -> np.ndarray:
    """Combine the per-sample masks and the latched window decisions into fault bits."""
    bits = np.where(drop, int(SensorFault.ACCEL_DROPOUT), 0).astype(np.int64)
    bits |= np.where(jump, int(SensorFault.ENCODER_JUMP), 0)
    bits |= np.where(slip, int(SensorFault.ENCODER_SLIP), 0)
    for j, kind in enumerate(WINDOW_KINDS):
        bits |= np.where(held[..., j], int(kind), 0)
    return bits


def _hold(x: np.ndarray, good: np.ndarray) -> np.ndarray:
    # Last good value (the first sample's, or 0, before any): what the streaming form keeps.
    first = np.where(good[..., :1], x[..., :1], 0.0)
    idx = np.maximum.accumulate(np.where(good, np.arange(x.shape[-1]), -1), axis=-1)
    held = np.take_along_axis(x, np.maximum(idx, 0), axis=-1)
    return np.where(idx >= 0, held, first)


def second_difference(enc: np.ndarray, dt: float) -> np.ndarray:
    """``(x_k - 2x_{k-1} + x_{k-2}) / dt²`` ``(..., N)`` [m/s²], zero for the first two samples."""
    out = np.zeros_like(enc)
    out[..., 2:] = (enc[..., 2:] - 2 * enc[..., 1:-1] + enc[..., :-2]) / (dt * dt)
    return out


def _extend_back(bits: np.ndarray, thr: FaultThresholds) -> np.ndarray:
    # Each onset of a window-decided fault moves back by its window (the evidence it waited for).
    out = bits.copy()
    N = bits.shape[-1]
    for kind in SensorFault:
        on = (bits & int(kind)) != 0
        if kind in (SensorFault.ENCODER_JUMP, SensorFault.ENCODER_SLIP):
            continue  # per-sample tests: no evidence window
        # (a window test decides every n_decide samples: its evidence may be that much older)
        n = {SensorFault.ACCEL_STUCK: thr.n_stuck + thr.n_decide - 1,
             SensorFault.ACCEL_DROPOUT: thr.n_dropout}.get(kind, thr.n_window + thr.n_decide - 1)
        onset = on & ~np.concatenate([np.zeros_like(on[..., :1]), on[..., :-1]], axis=-1)
        reach = np.zeros_like(on)
        for lag in range(1, min(n, N)):
            reach[..., : N - lag] |= onset[..., lag:]
        out |= np.where(reach, int(kind), 0)
    return out


def detect_faults(t: ArrayLike, encoder_m: ArrayLike, accel_m_s2: ArrayLike, *,
                  accelerometer: AccelerometerSpec, encoder: EncoderSpec | None = None,
                  spec: FaultSpec | None = None, timestamps: ArrayLike | None = None
                  ) -> FaultReport:
    """Detect accelerometer and encoder faults of one or more struts.

    Parameters
    ----------
    t
        ``(N,)`` sample times [s], uniform.
    encoder_m, accel_m_s2
        ``(..., N)`` encoder [m] and accelerometer [m/s², gravity and
        centripetal terms removed]; NaN marks a missing sample.
    accelerometer, encoder
        Data sheets the thresholds come from; without ``encoder`` the jump
        test has no count allowance.
    spec
        Windows and factors (default :class:`FaultSpec`).
    timestamps
        ``(N,)`` the samples' actual times [s] when ``t`` is their nominal time
        base (a jittered clock): the slip and noise tests allow for the motion
        over each sample's offset. Without it the samples are at ``t``.

    Returns
    -------
    FaultReport
        Causal per-sample bits (equal to :class:`FaultMonitor`'s) and the
        offline bits with each onset moved back by its evidence window.
    """
    t = as_time(t, min_samples=10)
    dt = sample_period(t)
    spec = FaultSpec() if spec is None else spec
    thr = fault_thresholds(spec, accelerometer, dt, encoder)
    enc = np.asarray(encoder_m, dtype=float)
    acc = np.asarray(accel_m_s2, dtype=float)
    N = t.size
    if enc.shape != acc.shape or enc.shape[-1] != t.size:
        raise DataError(f"encoder_m, accel_m_s2: shapes {enc.shape}, {acc.shape}; expected "
                        f"equal, (..., {t.size}) like t")
    dead = dead_value(acc, thr)
    run = np.arange(N) - np.maximum.accumulate(np.where(dead, -1, np.arange(N)), axis=-1)
    drop = ~np.isfinite(acc) | (run >= thr.n_dropout)
    # Dead values are held from their first sample on, before they count as a dropout.
    acc_h = _hold(acc, np.isfinite(acc) & ~dead)
    enc_h = _hold(enc, np.isfinite(enc))
    d2 = second_difference(enc_h, dt)
    jump = np.abs(d2) > thr.jump_m / (dt * dt)
    offsets = None
    if timestamps is not None:
        stamps = np.asarray(timestamps, dtype=float)
        if stamps.shape != t.shape or not np.isfinite(stamps).all():
            raise DataError(f"timestamps: shape {stamps.shape}; expected finite times "
                            f"{t.shape} like t")
        offsets = stamps - t
    excess = encoder_excess(enc_h, offsets, dt)
    slip = slip_mask(excess, acc_change(acc_h), thr)
    sos = lowpass_sos(thr)
    # A jump or slip is the encoder's fault, not evidence about the accelerometer: left
    # out of the acceleration the sign and scale tests compare with.
    e_lp = signal.sosfilt(sos, np.where(jump | slip, 0.0, d2), axis=-1)
    # The encoder's Δ² is centred one sample back: delay the accelerometer to match.
    a_in = np.concatenate([acc_h[..., :1], acc_h[..., :-1]], axis=-1)
    a_lp, _ = signal.sosfilt(sos, a_in, axis=-1, zi=lowpass_zi(sos, a_in[..., 0]))
    W = thr.n_window

    def pad(x: np.ndarray, value: float | bool | None = None) -> np.ndarray:
        head = np.broadcast_to(x[..., :1] if value is None else np.asarray(value, x.dtype),
                               (*x.shape[:-1], W - 1))
        return np.concatenate([head, x], axis=-1)

    windows = [sliding_window_view(a, W, axis=-1) for a in
               (pad(acc_h), pad(drop, True), pad(a_lp), pad(e_lp), pad(enc_h), pad(excess, 0.0))]
    n_kinds = len(WINDOW_KINDS)
    held = np.empty((*acc.shape[:-1], N, n_kinds), dtype=bool)
    previous = np.zeros((*acc.shape[:-1], n_kinds), dtype=np.int8)
    last_bad = np.full(acc.shape[:-1], NEVER, dtype=np.int64)
    hop = thr.n_decide
    for start in range(0, N, _CHUNK):
        stop = min(N, start + _CHUNK)
        # The window tests decide at the samples k % n_decide == 0 only (as the stream does).
        first = -start % hop
        dec = np.full((*acc.shape[:-1], stop - start, n_kinds), -1, dtype=np.int8)
        dec[..., first::hop, :] = decide(thr, *(w[..., start + first:stop:hop, :]
                                                for w in windows))
        held[..., start:stop, :], last_bad = latch_rows(thr, dec, previous, drop[..., start:stop],
                                                        np.arange(start, stop), last_bad)
        previous = held[..., stop - 1, :].astype(np.int8)
    bits = bits_of(drop, jump, slip, held)
    return FaultReport(bits=bits, offline_bits=_extend_back(bits, thr), dt=dt)
