"""Rauch–Tung–Striebel smoother over a stored filter pass (batched)."""

from __future__ import annotations

import numpy as np

from estimation.errors import DataError
from estimation.filters.kalman import FilterRun
from estimation.filters.models import StateSpaceModel

__all__ = ["rts_smooth", "rts_smooth_arrays"]


def rts_smooth(model: StateSpaceModel, run: FilterRun) -> tuple[np.ndarray, np.ndarray]:
    """Smooth a :class:`FilterRun` made with ``keep_covariance=True``.

    Returns
    -------
    x, P
        Smoothed states ``(..., N, n)`` and covariances ``(..., N, n, n)``:
        the estimate given every sample, for offline use (not causal).
    """
    if run.P_prior is None:
        raise DataError("run.P_prior: None; run the filter with keep_covariance=True")
    return rts_smooth_arrays(run.x_prior, run.P_prior, run.x, run.P, model.F)


def rts_smooth_arrays(
    x_prior: np.ndarray, P_prior: np.ndarray, x: np.ndarray, P: np.ndarray,
    F: np.ndarray, *, F_index: np.ndarray | None = None, breaks: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Rauch–Tung–Striebel recursion over stored priors and posteriors, in segments.

    Parameters
    ----------
    x_prior, P_prior, x, P
        ``(..., N, n)`` and ``(..., N, n, n)``: prediction and posterior at each sample.
    F
        The transition into each sample: ``(n, n)`` for all, or a table
        ``(K, ..., n, n)`` indexed per sample by ``F_index`` ``(N,)`` (an
        irregular time base: one transition per distinct step).
    breaks
        ``(..., N)`` booleans: True where sample ``k`` starts a new segment
        (a filter restart, a fault), so nothing is smoothed from ``k`` back into
        ``k - 1``: the estimate at ``k - 1`` is its filtered one, and each
        segment is smoothed on its own.

    Returns
    -------
    x, P
        Smoothed states and covariances, shapes of ``x``, ``P``.
    """
    xs, Ps = x.copy(), P.copy()
    F = np.asarray(F, dtype=float)
    for k in range(x.shape[-2] - 2, -1, -1):
        P_pred = P_prior[..., k + 1, :, :]
        Fk = F if F_index is None else F[F_index[k + 1]]
        # Gain C = P_k Fᵀ P_pred⁻¹. P_pred spans many decades (1e-14 m² to
        # 1e-2 (m/s²)²), so it is inverted after scaling to unit diagonal.
        d = 1.0 / np.sqrt(np.diagonal(P_pred, axis1=-2, axis2=-1))
        scaled = P_pred * d[..., :, None] * d[..., None, :]
        C = P[..., k, :, :] @ np.swapaxes(Fk, -1, -2) @ (
            np.linalg.inv(scaled) * d[..., :, None] * d[..., None, :])
        if breaks is not None:
            C = np.where(breaks[..., k + 1, None, None], 0.0, C)
        dx = xs[..., k + 1, :] - x_prior[..., k + 1, :]
        xs[..., k, :] = x[..., k, :] + np.einsum("...ij,...j->...i", C, dx)
        dP = Ps[..., k + 1, :, :] - P_pred
        Ps[..., k, :, :] = P[..., k, :, :] + C @ dP @ np.swapaxes(C, -1, -2)
    return xs, Ps
