"""The strut filter's innovation log-likelihood, cheap enough for an optimiser.

Once its covariance has converged the Kalman filter is a linear
time-invariant system from the measurements to the innovations,

    x⁻[k+1] = F (I - K H) x⁻[k] + F K z[k],     e[k] = z[k] - H x⁻[k],

with the DARE gain ``K`` (:mod:`estimation.filters.steady_state`). Its
closed-loop matrix is brought to complex Schur form ``U T Uᴴ`` (unitary, so
no conditioning is lost), after which each Schur coordinate is a first-order
recursion driven by the data and by the coordinates below it: one
:func:`scipy.signal.lfilter` call per state, in compiled code. A whole 10 s,
1 kHz recording costs well under a millisecond beyond the DARE solve.

The states are first scaled by their steady-state standard deviations so
that metres of position and m/s² of acceleration do not share one rounding
error.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import schur, solve_discrete_are
from scipy.signal import lfilter

from estimation.errors import DataError, EstimationError
from estimation.filters.models import StateSpaceModel, StrutModelSpec, strut_model
from estimation.filters.steady_state import SteadyState

__all__ = ["Innovations", "innovation_log_likelihood", "steady_innovations"]


@dataclass(frozen=True)
class Innovations:
    """Steady-state innovations of a recording.

    Attributes
    ----------
    e
        ``(N, m)`` innovations (encoder [m], accelerometer [m/s²]).
    S
        ``(m, m)`` their steady-state covariance.
    gain
        The DARE solution used.
    """

    e: np.ndarray
    S: np.ndarray
    gain: SteadyState


def _doubling(F: np.ndarray, H: np.ndarray, Q: np.ndarray, R: np.ndarray,
              max_iter: int = 60) -> np.ndarray | None:
    """Predicted covariance of the filter DARE by the structured doubling algorithm.

    ``A₀ = Fᵀ``, ``G₀ = Hᵀ R⁻¹ H``, ``H₀ = Q``; each step squares the
    closed loop, so a pole at ``1 - ε`` needs about ``log₂(1/ε)`` steps.
    Only 8×8 solves and products: a threaded BLAS's triangular solves,
    which scipy's DARE ends with, cost a thousand times more on such sizes.
    Returns None when it does not converge.
    """
    n = F.shape[0]
    eye = np.eye(n)
    A, G, X = F.T.copy(), H.T @ np.linalg.solve(R, H), Q.copy()
    for _ in range(max_iter):
        W = eye + G @ X
        WA = np.linalg.solve(W, A)
        WG = np.linalg.solve(W, G)
        X_next = X + A.T @ X @ WA
        G = G + A @ WG @ A.T
        A = A @ WA
        done = np.max(np.abs(X_next - X)) <= 1e-13 * np.max(np.abs(X_next))
        X = 0.5 * (X_next + X_next.T)
        if not np.all(np.isfinite(X)):
            return None
        if done:
            return X
    return None


def _scaled_steady_state(model: StateSpaceModel) -> SteadyState:
    """The DARE solution of ``model`` (as :func:`steady_state`), solved on scaled states.

    Positions in metres next to accelerations in m/s² put fifteen decades
    into one DARE; scaled by ``sqrt(diag Q)`` the problem is well conditioned.
    The doubling algorithm solves it; scipy's QZ-based solver is the fallback.
    """
    q = np.sqrt(np.diagonal(model.Q))
    s = np.where(q > 0, q, q.max() * 1e-6 + 1e-300)
    F = model.F / s[:, None] * s[None, :]
    Q = model.Q / s[:, None] / s[None, :]
    H = model.H * s[None, :]
    P_s = _doubling(F, H, Q, model.R)
    if P_s is None:
        try:
            P_s = solve_discrete_are(F.T, H.T, Q, model.R)
        except (np.linalg.LinAlgError, ValueError) as exc:
            raise EstimationError(f"model: no stabilising DARE solution ({exc})") from exc
    P_prior = P_s * s[:, None] * s[None, :]
    S = model.H @ P_prior @ model.H.T + model.R
    K = np.linalg.solve(S, model.H @ P_prior).T
    I_KH = np.eye(model.dim_x) - K @ model.H
    return SteadyState(P_prior=P_prior, P=I_KH @ P_prior @ I_KH.T + K @ model.R @ K.T, K=K, S=S)


def _small_product(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a @ b`` for ``a`` ``(p, q)`` with small ``q`` and long ``b`` ``(q, N)``."""
    out = a[:, :1] * b[:1]
    for j in range(1, a.shape[1]):
        out = out + a[:, j:j + 1] * b[j:j + 1]
    return out


def steady_innovations(spec: StrutModelSpec, dt: float, z: np.ndarray) -> Innovations:
    """Innovations of the constant-gain strut filter over ``z`` ``(N, 2)`` from ``x⁻[0] = 0``.

    ``z`` holds ``[encoder - encoder[0], accel - bias]`` [m, m/s²], so a
    zero initial state is the strut at rest where the recording starts.

    Raises
    ------
    DataError
        ``z`` not ``(N, 2)`` or not finite.
    EstimationError
        No stabilising DARE solution for ``spec``.
    """
    z = np.asarray(z, dtype=float)
    if z.ndim != 2 or z.shape[1] != 2 or not np.all(np.isfinite(z)):
        raise DataError(f"z: shape {z.shape} or non-finite entries; expected finite (N, 2)")
    model = strut_model(spec, dt)
    gain = _scaled_steady_state(model)
    n = model.dim_x
    scale = np.sqrt(np.maximum(np.diagonal(gain.P_prior), 1e-300))
    A = model.F @ (np.eye(n) - gain.K @ model.H)
    A_s = A * (1.0 / scale)[:, None] * scale[None, :]
    B_s = (model.F @ gain.K) / scale[:, None]
    H_s = model.H * scale[None, :]
    T, U = schur(A_s, output="complex")
    # Products by broadcasting, not BLAS: these are (8, 2) x (2, N) shapes, for
    # which a threaded BLAS spends more time waking threads than computing.
    drive = _small_product(U.conj().T @ B_s, z.T)     # (n, N) input of each Schur coordinate
    w = np.zeros((n, z.shape[0]), dtype=complex)
    for i in range(n - 1, -1, -1):
        u = drive[i] if i + 1 == n else drive[i] + _small_product(T[i:i + 1, i + 1:], w[i + 1:])[0]
        # w[k+1] = T_ii w[k] + u[k], w[0] = 0.
        w[i] = lfilter([0.0, 1.0], [1.0, -T[i, i]], u)
    e = z - _small_product(H_s @ U, w).real.T
    return Innovations(e=e, S=gain.S, gain=gain)


def innovation_log_likelihood(spec: StrutModelSpec, dt: float, z: np.ndarray, *,
                              skip: int = 0) -> float:
    """Gaussian log-likelihood of the steady-state innovations, samples ``skip:`` on.

    Same quantity as :func:`estimation.filters.tuning.log_likelihood` once the
    filter's covariance has converged.
    """
    inn = steady_innovations(spec, dt, z)
    e = inn.e[skip:]
    S_inv = np.linalg.inv(inn.S)
    _, logdet = np.linalg.slogdet(inn.S)
    maha = np.einsum("ki,ij,kj->", e, S_inv, e)
    return float(-0.5 * (e.shape[0] * (logdet + 2 * np.log(2 * np.pi)) + maha))
