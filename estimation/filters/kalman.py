"""Kalman predict/update as pure functions on arrays, batched over leading axes.

Shapes: states ``(..., n)``, covariances ``(..., n, n)``, measurements
``(..., m)``; the leading axes ``...`` are independent struts or runs and
broadcast. The update uses the Joseph form, as ``filterpy`` does, so the
numbers agree with the filterpy reference of the tests (``tests/reference_filters.py``) to
rounding.

A channel can be left out of an update (missing sample, gated outlier) with
a boolean ``use`` mask: its row of ``H`` is zeroed and its innovation set to
zero, which is exactly an update with the remaining channels only.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from estimation.errors import DataError, EstimationError
from estimation.filters.models import StateSpaceModel

__all__ = ["FilterRun", "covariance_pass", "innovation", "predict", "run_filter", "update"]


def predict(x: np.ndarray, P: np.ndarray, F: np.ndarray, Q: np.ndarray
            ) -> tuple[np.ndarray, np.ndarray]:
    """One prediction step: ``x' = F x``, ``P' = F P Fᵀ + Q`` (shapes kept)."""
    x = np.einsum("...ij,...j->...i", F, x)
    P = F @ P @ np.swapaxes(F, -1, -2) + Q
    return x, P


def innovation(x: np.ndarray, P: np.ndarray, z: np.ndarray, H: np.ndarray, R: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray]:
    """Innovation ``y = z - H x`` ``(..., m)`` and its covariance ``S`` ``(..., m, m)``."""
    y = z - np.einsum("...ij,...j->...i", H, x)
    S = H @ P @ np.swapaxes(H, -1, -2) + R
    return y, S


def update(x: np.ndarray, P: np.ndarray, z: np.ndarray, H: np.ndarray, R: np.ndarray,
           use: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """One Joseph-form measurement update.

    Parameters
    ----------
    x, P
        Prior ``(..., n)``, ``(..., n, n)``.
    z
        Measurement ``(..., m)``; entries where ``use`` is False are ignored
        (they may be NaN).
    H, R
        ``(m, n)`` and ``(m, m)`` (or batched ``(..., m, n)``, ``(..., m, m)``).
    use
        Optional boolean ``(..., m)``: channels that take part.

    Returns
    -------
    x, P, y, S
        Posterior state and covariance, innovation ``(..., m)`` and its
        covariance ``(..., m, m)`` (of the full ``H``, before masking).
    """
    z = np.asarray(z, dtype=float)
    if use is None and not np.all(np.isfinite(z)):
        raise DataError("z: NaN or inf measurement; pass use=False for missing channels")
    y, S = innovation(x, P, np.where(np.isfinite(z), z, 0.0), H, R)
    H_used, R_used, y_used = H, R, y
    if use is not None:
        use = np.asarray(use, dtype=bool)
        H_used = np.where(use[..., :, None], H, 0.0)
        off = use[..., :, None] & use[..., None, :]
        eye = np.eye(R.shape[-1], dtype=bool)
        R_used = np.where(off, R, np.where(eye, 1.0, 0.0))
        y_used = np.where(use, y, 0.0)
    PHT = P @ np.swapaxes(H_used, -1, -2)
    S_used = H_used @ PHT + R_used
    K = np.swapaxes(np.linalg.solve(S_used, np.swapaxes(PHT, -1, -2)), -1, -2)
    x = x + np.einsum("...ij,...j->...i", K, y_used)
    I_KH = np.eye(P.shape[-1]) - K @ H_used
    P = I_KH @ P @ np.swapaxes(I_KH, -1, -2) + K @ R_used @ np.swapaxes(K, -1, -2)
    return x, P, y, S


@dataclass(frozen=True)
class FilterRun:
    """Arrays of a filter pass over ``N`` samples (batch axes ``...`` first).

    Attributes
    ----------
    x_prior, P_prior
        Predicted state ``(..., N, n)`` and covariance ``(..., N, n, n)``
        at each sample, before its update.
    x, P
        Filtered state and covariance after the update at each sample.
        ``P`` holds only the diagonal ``(..., N, n)`` when the run was made
        with ``keep_covariance=False`` (and then ``P_prior`` is None).
    y, S
        Innovation ``(..., N, m)`` and its covariance ``(..., N, m, m)``.
    used
        Boolean ``(..., N, m)``: channels that entered the update.
    gated
        Boolean ``(..., N, m)``: finite measurements rejected by the gate.
    nis_channel
        ``y_j² / S_jj`` ``(..., N, m)``, χ² with 1 dof per channel.
    """

    x_prior: np.ndarray
    P_prior: np.ndarray | None
    x: np.ndarray
    P: np.ndarray
    y: np.ndarray
    S: np.ndarray
    used: np.ndarray
    gated: np.ndarray
    nis_channel: np.ndarray


def _check_inputs(model: StateSpaceModel, z: np.ndarray, x0: np.ndarray, P0: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    z = np.asarray(z, dtype=float)
    if z.ndim >= 1 and model.dim_z == 1 and z.shape[-1] != 1:
        z = z[..., None]
    if z.ndim < 2 or z.shape[-1] != model.dim_z:
        raise DataError(f"z: shape {z.shape}; expected (..., N, {model.dim_z})")
    if z.shape[-2] < 1:
        raise DataError("z: no samples; expected N >= 1")
    x0 = np.asarray(x0, dtype=float)
    P0 = np.asarray(P0, dtype=float)
    n = model.dim_x
    if x0.shape[-1:] != (n,) or P0.shape[-2:] != (n, n):
        raise DataError(f"x0, P0: shapes {x0.shape}, {P0.shape}; expected (..., {n}), "
                        f"(..., {n}, {n})")
    if not (np.all(np.isfinite(x0)) and np.all(np.isfinite(P0))):
        raise DataError("x0, P0: non-finite entry; expected finite")
    return z, x0, P0


def run_filter(model: StateSpaceModel, z: np.ndarray, x0: np.ndarray, P0: np.ndarray, *,
               gate: np.ndarray | float | None = None, keep_covariance: bool = True
               ) -> FilterRun:
    """Filter a whole recording: update at each sample, then predict to the next.

    Parameters
    ----------
    model
        The state-space model (``dt`` is the sample period).
    z
        Measurements ``(..., N, m)`` (``(..., N)`` if ``m == 1``); NaN marks a
        missing sample, which is skipped and reported in ``used``.
    x0, P0
        Prior at the first sample ``(..., n)``, ``(..., n, n)``.
    gate
        Threshold on ``y_j² / S_jj`` per channel (scalar or ``(m,)``; ``inf``
        disables a channel's gate). A gated sample is left out of the update
        and flagged in ``gated``, never silently.
    keep_covariance
        Keep the full covariances (needed by the smoother); False keeps only
        the diagonal of ``P`` and saves memory on large batches.

    Raises
    ------
    DataError
        Bad shapes or non-finite prior.
    EstimationError
        The covariance stops being finite (diverged model).
    """
    z, x, P = _check_inputs(model, z, x0, P0)
    batch = np.broadcast_shapes(z.shape[:-2], x.shape[:-1], P.shape[:-2])
    N, m, n = z.shape[-2], model.dim_z, model.dim_x
    z = np.broadcast_to(z, (*batch, N, m))
    finite = np.isfinite(z)
    if P.ndim == 2 and gate is None and finite.all():
        return _run_shared(model, z, np.broadcast_to(x, (*batch, n)), P, keep_covariance)
    x = np.broadcast_to(x, (*batch, n)).copy()
    P = np.broadcast_to(P, (*batch, n, n)).copy()
    threshold = np.broadcast_to(np.inf if gate is None else np.asarray(gate, float), (m,))
    x_prior = np.empty((*batch, N, n))
    P_prior = np.empty((*batch, N, n, n)) if keep_covariance else None
    xs = np.empty((*batch, N, n))
    Ps = np.empty((*batch, N, n, n)) if keep_covariance else np.empty((*batch, N, n))
    ys = np.empty((*batch, N, m))
    Ss = np.empty((*batch, N, m, m))
    used = np.empty((*batch, N, m), dtype=bool)
    gated = np.empty((*batch, N, m), dtype=bool)
    for k in range(N):
        x_prior[..., k, :] = x
        if P_prior is not None:
            P_prior[..., k, :, :] = P
        zk = z[..., k, :]
        y, S = innovation(x, P, np.where(finite[..., k, :], zk, 0.0), model.H, model.R)
        nis_ch = y * y / np.diagonal(S, axis1=-2, axis2=-1)
        rejected = finite[..., k, :] & (nis_ch > threshold)
        use = finite[..., k, :] & ~rejected
        x, P, y, S = update(x, P, zk, model.H, model.R, use=None if use.all() else use)
        xs[..., k, :] = x
        if keep_covariance:
            Ps[..., k, :, :] = P
        else:
            Ps[..., k, :] = np.diagonal(P, axis1=-2, axis2=-1)
        ys[..., k, :], Ss[..., k, :, :] = y, S
        used[..., k, :], gated[..., k, :] = use, rejected
        if k + 1 < N:
            x, P = predict(x, P, model.F, model.Q)
    if not np.all(np.isfinite(Ps)):
        raise EstimationError("P: covariance became non-finite; check the model's F, Q and R")
    nis = ys * ys / np.diagonal(Ss, axis1=-2, axis2=-1)
    return FilterRun(x_prior=x_prior, P_prior=P_prior, x=xs, P=Ps, y=ys, S=Ss, used=used,
                     gated=gated, nis_channel=nis)


def covariance_pass(model: StateSpaceModel, P0: np.ndarray, N: int
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Covariances and gains of ``N`` full updates from ``P0`` ``(n, n)``.

    Without missing or gated samples they do not depend on the data, so one
    pass serves a whole batch of runs.

    Returns
    -------
    P_prior, P, S, K
        ``(N, n, n)``, ``(N, n, n)``, ``(N, m, m)`` and the gains ``(N, n, m)``.
    """
    n, m = model.dim_x, model.dim_z
    P_prior, Ps = np.empty((N, n, n)), np.empty((N, n, n))
    Ss, Ks = np.empty((N, m, m)), np.empty((N, n, m))
    eye = np.eye(n)
    H, R, F, Q = model.H, model.R, model.F, model.Q
    P = np.array(P0, dtype=float)
    for k in range(N):
        P_prior[k] = P
        PHT = P @ H.T
        S = H @ PHT + R
        K = np.linalg.solve(S, PHT.T).T
        I_KH = eye - K @ H
        P = I_KH @ P @ I_KH.T + K @ R @ K.T
        Ps[k], Ss[k], Ks[k] = P, S, K
        P = F @ P @ F.T + Q
    return P_prior, Ps, Ss, Ks


def _run_shared(model: StateSpaceModel, z: np.ndarray, x0: np.ndarray, P0: np.ndarray,
                keep_covariance: bool) -> FilterRun:
    batch, (N, m), n = z.shape[:-2], z.shape[-2:], model.dim_x
    P_prior, Ps, Ss, Ks = covariance_pass(model, P0, N)
    if not np.all(np.isfinite(Ps)):
        raise EstimationError("P: covariance became non-finite; check the model's F, Q and R")
    # Time on the first axis so each step is one BLAS product over the batch.
    zt = np.ascontiguousarray(np.moveaxis(z, -2, 0).reshape(N, -1, m))
    # x⁺ = x⁻ (I - K H)ᵀ + z Kᵀ: two products per step, no temporaries.
    A = np.ascontiguousarray(np.swapaxes(np.eye(n) - Ks @ model.H, -1, -2))
    KT = np.ascontiguousarray(np.swapaxes(Ks, -1, -2))
    FT = np.ascontiguousarray(model.F.T)
    x_prior = np.empty((N, zt.shape[1], n))
    xs = np.empty_like(x_prior)
    x_prior[0] = np.broadcast_to(x0, (*batch, n)).reshape(-1, n)
    for k in range(N):
        np.matmul(x_prior[k], A[k], out=xs[k])
        xs[k] += zt[k] @ KT[k]
        if k + 1 < N:
            np.matmul(xs[k], FT, out=x_prior[k + 1])
    ys = zt - x_prior @ model.H.T

    def back(a: np.ndarray) -> np.ndarray:
        return np.moveaxis(a.reshape(N, *batch, a.shape[-1]), 0, -2)

    def spread(a: np.ndarray) -> np.ndarray:
        return np.broadcast_to(a, (*batch, *a.shape))

    ys_b = back(ys)
    nis = ys_b * ys_b / np.diagonal(Ss, axis1=-2, axis2=-1)
    flags = np.zeros((*batch, N, m), dtype=bool)
    return FilterRun(
        x_prior=back(x_prior), P_prior=spread(P_prior) if keep_covariance else None,
        x=back(xs), P=spread(Ps if keep_covariance else np.diagonal(Ps, axis1=-2, axis2=-1)),
        y=ys_b, S=spread(Ss), used=~flags, gated=flags, nis_channel=nis)
