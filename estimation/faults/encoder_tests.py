"""The encoder's tests, judged against the accelerometer: slip, stuck, noise and delay.

The encoder reads the motor side of a servo-driven strut, which moves
smoothly at the sample rate: its third difference ``Δ³x`` is its
quantisation, and what it shows of the motion the strut-end accelerometer
shows too (below ``band_hz`` the strut end follows the motor). So

* ``ENCODER_SLIP`` (per sample): ``|Δ³x|`` beyond ``slip_counts`` counts plus
  the accelerometer's own change ``|Δa|·dt²`` over the same samples and what
  the readings' timing moves it by (a jittered clock): counts lost or gained,
  a step nobody felt;
* ``ENCODER_STUCK`` (window): the reading spans at most ``stuck_counts``
  counts over the window while the low-passed accelerometer shows motion the
  low-passed encoder acceleration does not (beyond ``stuck_snr`` times its
  noise, and the encoder's at most half the accelerometer's std);
* ``ENCODER_NOISE`` (window): the median ``|Δ³x|`` (less the timing allowance)
  beyond ``encoder_noise_factor`` times that of quantisation;
* ``ENCODER_LAG`` / ``ACCEL_DELAY`` (window, while both move by ``lag_motion_factor``
  times the motion threshold): the delay
  ``τ = -h/g`` of the fit ``a ≈ g·e + h·ė`` of the low-passed accelerometer on
  the low-passed encoder acceleration and its derivative (``e(t - τ) ≈ e - τ·ė``)
  beyond ``lag_tolerance_s``, undone below ``lag_release_s``.

Window decisions are ``-1`` (cannot judge), ``0`` (healthy) or ``1`` (fault),
latched like the accelerometer's (:func:`~estimation.faults.detect.latch`).
"""

from __future__ import annotations

import numpy as np

from estimation.faults.spec import FaultThresholds, SensorFault

__all__ = ["ENCODER_WINDOW_KINDS", "acc_change", "decide_encoder", "encoder_excess", "slip_mask",
           "third_difference", "timing_allowance"]

#: Window tests of this module, in the order of :func:`decide_encoder`'s decisions.
ENCODER_WINDOW_KINDS = (SensorFault.ENCODER_STUCK, SensorFault.ENCODER_NOISE,
                        SensorFault.ENCODER_LAG, SensorFault.ACCEL_DELAY)


def third_difference(enc: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``x_k - 3x_{k-1} + 3x_{k-2} - x_{k-3}`` and ``x_k - x_{k-3}`` ``(..., N)`` [m], zero
    for the first three samples."""
    out, span = np.zeros_like(enc), np.zeros_like(enc)
    out[..., 3:] = enc[..., 3:] - 3 * enc[..., 2:-1] + 3 * enc[..., 1:-2] - enc[..., :-3]
    span[..., 3:] = enc[..., 3:] - enc[..., :-3]
    return out, span


def timing_allowance(span3: np.ndarray, offsets: np.ndarray, dt: float) -> np.ndarray:
    """What the readings' timing moves ``Δ³x`` by [m] ``(..., N)``: the stencil's speed
    ``|x_k - x_{k-3}| / 3dt`` (``span3`` [m]) times ``|ε_k| + 3|ε_{k-1}| + 3|ε_{k-2}| +
    |ε_{k-3}|`` of the samples' offsets ``(N,)`` [s] from their nominal instants."""
    e = np.abs(offsets)
    weight = np.zeros_like(e)
    weight[3:] = e[3:] + 3 * e[2:-1] + 3 * e[1:-2] + e[:-3]
    return np.abs(span3) / (3 * dt) * weight


def slip_mask(excess: np.ndarray, acc_change: np.ndarray, thr: FaultThresholds) -> np.ndarray:
    """Per-sample slip test: ``excess`` ``(..., N)`` [m] (``|Δ³x|`` less its timing
    allowance, :func:`encoder_excess`) beyond the count allowance plus the
    accelerometer's largest change ``acc_change`` ``(..., N)`` [m/s²] over the same
    samples (times ``dt²``)."""
    return excess > thr.slip_m + acc_change * thr.dt * thr.dt


def encoder_excess(enc: np.ndarray, offsets: np.ndarray | None, dt: float) -> np.ndarray:
    """``max(|Δ³x| - timing allowance, 0)`` ``(..., N)`` [m] of held readings ``enc``
    (no allowance without ``offsets``: the readings taken at their nominal instants)."""
    d3, span3 = third_difference(enc)
    excess = np.abs(d3)
    if offsets is not None:
        excess = np.maximum(excess - timing_allowance(span3, offsets, dt), 0.0)
    return excess


def acc_change(acc_h: np.ndarray) -> np.ndarray:
    """``max |a_j - a_{j-1}|`` over ``j = k-2 .. k`` ``(..., N)`` [m/s²]: the change the
    samples of ``Δ³x_k`` (``k-3 .. k``) saw; zero where they are not all there."""
    da = np.zeros_like(acc_h)
    da[..., 1:] = np.abs(np.diff(acc_h, axis=-1))
    out = da.copy()
    out[..., 1:] = np.maximum(out[..., 1:], da[..., :-1])
    out[..., 2:] = np.maximum(out[..., 2:], da[..., :-2])
    return out


def decide_encoder(thr: FaultThresholds, enc: np.ndarray, a_lp: np.ndarray, e_lp: np.ndarray,
                   excess: np.ndarray, clean: np.ndarray) -> np.ndarray:
    """Decisions ``(..., 4)`` of :data:`ENCODER_WINDOW_KINDS` on trailing windows ``(..., W)``.

    ``enc``: the held encoder [m]; ``a_lp``, ``e_lp``: the low-passed accelerometer
    and encoder acceleration [m/s²]; ``excess``: :func:`encoder_excess` [m];
    ``clean`` ``(...)``: the accelerometer can be used over the window (no
    dropout, not stuck, not noisy).
    """
    out = np.full((*enc.shape[:-1], 4), -1, dtype=np.int8)
    # Stuck: flat reading while the accelerometer moves; healthy once it moves again.
    span = np.ptp(enc, axis=-1)
    recent = np.ptp(enc[..., -thr.n_stuck:], axis=-1)
    # The motion the accelerometer shows and the encoder does not (the low-pass's decay
    # after a move is in both): beyond the noise, and most of what the accelerometer shows
    # (a delay between the two leaves a residual of a move's decay in both).
    # Over the window's second half: the first lets the low-pass settle from what came
    # before (an accelerometer's dropout or fault ends with a step the low-pass rings on).
    half = enc.shape[-1] // 2
    a_h, e_h = a_lp[..., half:], e_lp[..., half:]
    r = a_h - e_h
    r = r - np.mean(r, axis=-1, keepdims=True)
    a_c = a_h - np.mean(a_h, axis=-1, keepdims=True)
    e_c = e_h - np.mean(e_h, axis=-1, keepdims=True)
    unseen = clean & (np.mean(r * r, axis=-1) > thr.stuck_motion_m_s2**2) \
        & (4 * np.mean(e_c * e_c, axis=-1) < np.mean(a_c * a_c, axis=-1))
    out[..., 0] = np.where(unseen & (span <= thr.stuck_m), 1,
                           np.where(recent > thr.stuck_m, 0, -1))
    # Noise: the median |Δ³x| beyond what the timing allows (a few slips or a jump do not
    # move a median).
    out[..., 1] = np.median(excess, axis=-1) > thr.encoder_noise_m
    # Delay: least squares of a on (e, ė), both centred, while both move.
    e, a = e_lp[..., 1:], a_lp[..., 1:]
    de = np.diff(e_lp, axis=-1) / thr.dt
    e = e - np.mean(e, axis=-1, keepdims=True)
    a = a - np.mean(a, axis=-1, keepdims=True)
    de = de - np.mean(de, axis=-1, keepdims=True)
    see, sdd, sed = (np.mean(x * y, axis=-1) for x, y in ((e, e), (de, de), (e, de)))
    sae, sad = np.mean(a * e, axis=-1), np.mean(a * de, axis=-1)
    det = see * sdd - sed * sed
    moving = (clean & (see > thr.lag_motion_m_s2**2) & (np.mean(a * a, axis=-1) > thr.lag_motion_m_s2**2)
              & (det > 0))
    with np.errstate(divide="ignore", invalid="ignore"):
        g = (sae * sdd - sad * sed) / np.where(moving, det, 1.0)
        h = (sad * see - sae * sed) / np.where(moving, det, 1.0)
        tau = np.where(moving & (g > 0), -h / np.where(g > 0, g, 1.0), np.nan)
    judged = np.isfinite(tau)
    for j, late in ((2, tau < -thr.lag_s), (3, tau > thr.lag_s)):
        out[..., j] = np.where(judged & late, 1,
                               np.where(judged & (np.abs(tau) < thr.lag_release_s), 0, -1))
    return out
