"""The same filters on :class:`filterpy.kalman.KalmanFilter`, one sample at a time.

Used as the reference in tests and benchmarks: :func:`reference_filter` and
:func:`reference_smoother` must give the numbers of
:func:`estimation.filters.kalman.run_filter` and
:func:`estimation.filters.smoother.rts_smooth` for one unbatched run. It lives
under ``tests/``, not in the package: nothing the package runs uses it
(``filterpy`` stays a dependency for the sigma points of
:mod:`kinematics.covariance`).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from filterpy.kalman import KalmanFilter

from estimation.filters.models import StateSpaceModel

__all__ = ["equilibrated_inv", "make_filterpy", "reference_filter", "reference_smoother"]


def make_filterpy(model: StateSpaceModel, x0: np.ndarray, P0: np.ndarray) -> KalmanFilter:
    """A ``filterpy`` filter holding copies of ``model``'s matrices and the prior."""
    kf = KalmanFilter(dim_x=model.dim_x, dim_z=model.dim_z)
    kf.F, kf.Q = model.F.copy(), model.Q.copy()
    kf.H, kf.R = model.H.copy(), model.R.copy()
    kf.x = np.asarray(x0, dtype=float).reshape(-1, 1).copy()
    kf.P = np.asarray(P0, dtype=float).copy()
    return kf


def reference_filter(model: StateSpaceModel, z: np.ndarray, x0: np.ndarray, P0: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray]:
    """Filter ``z`` ``(N, m)`` with filterpy (update, then predict); return ``x`` ``(N, n)``, ``P``."""
    kf = make_filterpy(model, x0, P0)
    z = np.asarray(z, dtype=float).reshape(len(z), model.dim_z)
    xs = np.empty((len(z), model.dim_x))
    Ps = np.empty((len(z), model.dim_x, model.dim_x))
    for k, zk in enumerate(z):
        kf.update(zk.reshape(-1, 1))
        xs[k], Ps[k] = kf.x[:, 0], kf.P
        if k + 1 < len(z):
            kf.predict()
    return xs, Ps


def equilibrated_inv(P: np.ndarray) -> np.ndarray:
    """Inverse of a covariance ``(n, n)`` after scaling it to unit diagonal.

    The strut model's predicted covariance spans ~12 decades (condition
    number ~1e13); scaled, it is ~1e3, so this inverse keeps ~13 digits
    where a plain one keeps ~3.
    """
    d = 1.0 / np.sqrt(np.diagonal(P))
    return np.linalg.inv(P * d[:, None] * d[None, :]) * d[:, None] * d[None, :]


def reference_smoother(model: StateSpaceModel, z: np.ndarray, x0: np.ndarray, P0: np.ndarray,
                       *, inv: Callable[[np.ndarray], np.ndarray] = equilibrated_inv
                       ) -> tuple[np.ndarray, np.ndarray]:
    """RTS-smooth ``z`` ``(N, m)`` with filterpy; return ``x`` ``(N, n)`` and ``P`` ``(N, n, n)``.

    ``inv`` is filterpy's matrix inverse (its default ``numpy.linalg.inv``
    loses digits on badly scaled covariances).
    """
    xs, Ps = reference_filter(model, z, x0, P0)
    kf = make_filterpy(model, x0, P0)
    xs_s, Ps_s, _, _ = kf.rts_smoother(xs[..., None], Ps, inv=inv)
    return xs_s[..., 0], Ps_s
