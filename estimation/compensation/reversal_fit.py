"""Learn a strut's play without a reference: the accelerometer sees the take-up at reversals.

After a reversal of the motor the nut stands still until the motor has taken
up the play ``w``; the encoder does not see this, the strut-end
accelerometer does (the nut lags, then is struck into motion). Around each
reversal ``j`` the accelerometer, integrated twice from the window's start,
minus the encoder's displacement is::

    y(t) = -(w/2) d(t) + beta a(t) + p_j(t) + (noise integrated twice)

``d`` the play operator's direction (:mod:`estimation.compensation.model`),
``beta a`` the structural deflection (``beta ≈ -1/ω²``), ``p_j`` a cubic per
window that takes the unknown start velocity, the accelerometer's bias and
the slow change of gravity along the strut. ``w`` and ``beta`` are shared by
all windows; linear least squares, iterated on ``d``'s width. Optional
shared periodic columns measure how well the once-per-turn lead error is
seen this way (at machining speeds, poorly: its acceleration
``(2 pi v / lead)² A`` is under the accelerometer's noise); the result's
``periodic_stds_m`` says by how much.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.integrate import cumulative_trapezoid

from estimation.compensation.design import (
    LeastSquares,
    direction,
    encoder_step,
    least_squares,
)
from estimation.compensation.model import EncoderCompensation, periodic_basis
from estimation.compensation.reference_fit import amplitude_phase
from estimation.errors import DataError
from estimation.sensors.validation import as_finite, as_time

__all__ = ["BacklashFit", "fit_backlash_from_accelerometer", "reversal_indices"]


@dataclass(frozen=True, eq=False)
class BacklashFit:
    """The play learned from the accelerometer, and what the fit saw.

    Attributes
    ----------
    compensation
        An :class:`EncoderCompensation` with the play only (``method =
        "accelerometer"``; no lead-error table).
    reversals
        Reversal windows used.
    deflection_coefficient
        ``beta`` [s²] (about ``-1/ω²`` of the structural mode).
    periodic_amplitudes_m, periodic_stds_m
        Amplitudes of the periodic lead-error harmonics fitted alongside and
        their stds [m] (empty unless asked for).
    notes
        What could not be identified and why.
    """

    compensation: EncoderCompensation
    reversals: int
    deflection_coefficient: float
    periodic_amplitudes_m: tuple[float, ...]
    periodic_stds_m: tuple[float, ...]
    notes: tuple[str, ...]


def reversal_indices(encoder_m: NDArray[np.float64], width_m: float
                     ) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    """Where the take-up of a play ``width_m`` [m] starts and ends at each reversal, ``(R,)`` each.

    The start is the last sample with the play engaged before the reversal,
    the end the first with it engaged on the other side: there the nut, at
    rest since the start, is struck into motion again and the accelerometer
    sees it.
    """
    d, known = direction(encoder_m, width_m)
    ends = np.flatnonzero(known & (np.abs(d) > 0.999))
    signs = np.sign(d[ends])
    flips = np.flatnonzero(np.diff(signs) != 0)
    return ends[flips].astype(np.intp), ends[flips + 1].astype(np.intp)


def _windows(x: NDArray[np.float64], width: float, half: int
             ) -> tuple[list[tuple[int, int, int]], int]:
    # A reversal where the motor lingers near its turning point for more than
    # a quarter of the window (a dwell, a reversal from rest, the servo
    # creeping back) spreads the take-up into a slow displacement that the
    # per-window cubic takes for drift: left out.
    starts, revs = reversal_indices(x, width)
    out, slow = [], 0
    for j, r in enumerate(revs):
        near = np.abs(x[max(starts[j] - half, 0):r + 1] - x[starts[j]]) <= width
        if np.count_nonzero(near) > half // 2:
            slow += 1
            continue
        lo_gap = (r - revs[j - 1]) // 2 if j > 0 else half
        hi_gap = (revs[j + 1] - r) // 2 if j + 1 < len(revs) else half
        lo, hi = max(r - min(half, lo_gap), 0), min(r + min(half, hi_gap), x.size)
        if hi - lo >= 12:
            out.append((int(lo), int(hi), int(r)))
    return out, slow


def fit_backlash_from_accelerometer(
    t: ArrayLike,
    encoder_m: ArrayLike,
    accel_m_s2: ArrayLike,
    *,
    screw_lead_m: float,
    window_s: float = 0.12,
    harmonics: int = 0,
    iterations: int = 10,
    source: str = "",
) -> BacklashFit:
    """Fit the play ``w`` of one strut from its encoder and strut-end accelerometer.

    Parameters
    ----------
    t, encoder_m, accel_m_s2
        ``(N,)`` uniformly sampled times [s], encoder readings [m] and the
        axial accelerometer reading [m/s²] (bias and gravity need not be
        removed: the per-window cubic takes them).
    screw_lead_m
        Screw lead [m] (for the optional periodic columns).
    window_s
        Length of the window around each reversal [s], shortened so that
        windows do not overlap.
    harmonics
        Periodic lead-error harmonics fitted alongside (0: none).
    iterations
        Refits of the play width.
    source
        The recording, stored in the compensation.
    """
    tt = as_time(t, min_samples=10)
    x = as_finite("encoder_m", encoder_m, unit="m")
    a = as_finite("accel_m_s2", accel_m_s2, unit="m/s²")
    for name, arr in (("encoder_m", x), ("accel_m_s2", a)):
        if arr.shape != tt.shape:
            raise DataError(f"{name}: shape {arr.shape}; expected {tt.shape} like t")
    dt = float(np.median(np.diff(tt)))
    hysteresis = 4.0 * encoder_step(x)
    half = max(round(0.5 * window_s / dt), 5)
    notes: list[str] = []
    width = hysteresis
    fit: LeastSquares | None = None
    windows: list[tuple[int, int, int]] = []
    slow = 0
    for _ in range(iterations):
        windows, slow = _windows(x, width, half)
        if not windows:
            break
        fit = _fit_windows(tt, x, a, windows, width, half, screw_lead_m, harmonics)
        new_width = max(float(fit.coefficients[0]), 0.0)
        if abs(new_width - width) < 1e-9:
            break
        width = max(new_width, hysteresis)
    if slow:
        notes.append(f"{slow} reversal(s) left out: the motor lingered at the turning point over a "
                     f"quarter of the "
                     f"{window_s} s window (from rest or a dwell), too slow for the accelerometer")
    if fit is None:
        notes.append("backlash not identified: no reversal of the encoder in the data" if not slow
                     else "backlash not identified: no reversal with a quick take-up")
        comp = EncoderCompensation(screw_lead_m=screw_lead_m, method="accelerometer",
                                   table_positions_m=(float(x.mean()),), source=source)
        return BacklashFit(comp, 0, float("nan"), (), (), tuple(notes))
    theta, cov = fit.coefficients, fit.covariance
    amps = [amplitude_phase(theta[[2 + k, 2 + harmonics + k]],
                            cov[np.ix_([2 + k, 2 + harmonics + k], [2 + k, 2 + harmonics + k])])
            for k in range(harmonics)]
    comp = EncoderCompensation(
        backlash_m=max(float(theta[0]), 0.0), backlash_std_m=float(np.sqrt(cov[0, 0])),
        backlash_identified=True, table_positions_m=(float(x.mean()),),
        screw_lead_m=screw_lead_m, residual_rms_m=float(np.sqrt(np.mean(fit.residual**2))),
        method="accelerometer", source=source)
    return BacklashFit(comp, len(windows), float(theta[1]),
                       tuple(p[0] for p in amps), tuple(p[1] for p in amps), tuple(notes))


def _fit_windows(tt: NDArray[np.float64], x: NDArray[np.float64], a: NDArray[np.float64],
                 windows: list[tuple[int, int, int]], width: float, half: int,
                 screw_lead_m: float, harmonics: int) -> LeastSquares:
    dt = float(tt[1] - tt[0])
    d, _ = direction(x, width)
    y_parts, a_parts, x_parts, d_parts, blocks = [], [], [], [], []
    for lo, hi, r in windows:
        aw = a[lo:hi] - a[lo:hi].mean()
        pos = cumulative_trapezoid(cumulative_trapezoid(aw, dx=dt, initial=0.0), dx=dt, initial=0.0)
        y_parts.append(pos - (x[lo:hi] - x[lo]))
        a_parts.append(aw)
        x_parts.append(x[lo:hi])
        d_parts.append(d[lo:hi])
        blocks.append(np.vander((tt[lo:hi] - tt[r]) / (half * dt), 4, increasing=True))
    y = np.concatenate(y_parts)
    poly = np.zeros((y.size, 4 * len(blocks)))
    row = 0
    for j, block in enumerate(blocks):
        poly[row:row + block.shape[0], 4 * j:4 * j + 4] = block
        row += block.shape[0]
    periodic = periodic_basis(np.concatenate(x_parts), screw_lead_m, harmonics)
    A = np.column_stack([-0.5 * np.concatenate(d_parts), np.concatenate(a_parts), periodic, poly])
    return least_squares(A, y)
