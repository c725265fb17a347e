"""The pieces shared by both ways of learning a compensation: design columns and least squares.

The direction column of the backlash depends on the play width it should
find (the take-up lasts ``w`` of reverse travel), so the fits iterate: a first
pass with a narrow play of a few encoder counts (a plain direction sign
with a hysteresis above the quantisation), then the play just fitted.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from estimation.compensation.model import play_operator

__all__ = ["LeastSquares", "count_reversals", "direction", "encoder_step", "least_squares"]


def encoder_step(encoder_m: NDArray[np.float64]) -> float:
    """The smallest change between successive readings [m]: the count, or a floor of 1 nm."""
    steps = np.abs(np.diff(encoder_m))
    steps = steps[steps > 1e-12]
    return float(max(steps.min(), 1e-9)) if steps.size else 1e-9


def direction(encoder_m: NDArray[np.float64], width_m: float) -> tuple[NDArray[np.float64],
                                                                          NDArray[np.bool_]]:
    """Direction ``d`` in [-1, 1] ``(N,)`` behind a play ``width_m``, and where it is known.

    ``d = (x - play(x)) / (w/2)``; ``known`` is False before the first motion
    of more than the play (from which side it is engaged is a guess there).
    """
    nut = play_operator(encoder_m, width_m)
    d = (encoder_m - nut) / (0.5 * width_m)
    moved = np.flatnonzero(np.abs(encoder_m - encoder_m[0]) > width_m)
    known = np.zeros(encoder_m.shape, dtype=bool)
    if moved.size:
        known[moved[0]:] = True
    return d, known


def count_reversals(d: NDArray[np.float64], known: NDArray[np.bool_]) -> int:
    """Number of completed reversals (``d`` running from one end of the play to the other)."""
    ends = np.sign(d[known & (np.abs(d) > 0.999)])
    return int(np.count_nonzero(np.diff(ends) != 0)) if ends.size else 0


@dataclass(frozen=True)
class LeastSquares:
    """A linear least-squares fit ``y ≈ A θ``.

    Attributes
    ----------
    coefficients
        ``(p,)`` θ.
    covariance
        ``(p, p)`` covariance of θ, the white-noise one inflated by the
        residual's correlation time (``inflation²``).
    residual
        ``(N,)`` ``y - A θ``.
    inflation
        ``sqrt(1 + 2 Σ ρ_k)`` over the residual's autocorrelation up to its
        first zero: the factor by which correlated residuals widen the stds.
    rank
        Numerical rank of ``A``.
    """

    coefficients: NDArray[np.float64]
    covariance: NDArray[np.float64]
    residual: NDArray[np.float64]
    inflation: float
    rank: int


def _correlation_inflation(residual: NDArray[np.float64]) -> float:
    r = residual - residual.mean()
    n = r.size
    if n < 4 or not np.any(r):
        return 1.0
    spectrum = np.fft.rfft(r, 2 * n)
    acf = np.fft.irfft(spectrum * np.conj(spectrum))[:n]
    acf = acf / acf[0]
    first_negative = np.flatnonzero(acf <= 0)
    stop = int(first_negative[0]) if first_negative.size else n
    return float(np.sqrt(max(1.0, 1.0 + 2.0 * acf[1:stop].sum())))


def least_squares(A: NDArray[np.float64], y: NDArray[np.float64]) -> LeastSquares:
    """Solve ``min |y - A θ|`` with column scaling; the covariance allows for correlated residuals."""
    scale = np.linalg.norm(A, axis=0)
    scale[scale == 0] = 1.0
    As = A / scale
    theta_s, _, rank, _ = np.linalg.lstsq(As, y, rcond=None)
    residual = y - As @ theta_s
    dof = max(y.size - A.shape[1], 1)
    sigma2 = float(residual @ residual) / dof
    inflation = _correlation_inflation(residual)
    cov_s = np.linalg.pinv(As.T @ As) * sigma2 * inflation**2
    theta = theta_s / scale
    cov = cov_s / np.outer(scale, scale)
    return LeastSquares(theta, cov, residual, inflation, int(rank))
