"""The six strut filters as one batched filter: its discretised model and pure predict/update.

Two modes, same continuous model (:func:`estimation.filters.models.strut_model`,
one per strut, batched over the six):

- ``"full"``: the time-varying Kalman filter of :mod:`estimation.filters.kalman`
  (covariance propagated every step; exact; what the smoother needs);
- ``"steady"``: the constant-gain filter of
  :func:`estimation.filters.steady_state.steady_state` (covariance fixed at
  the DARE solution of the nominal period). About five times cheaper per step.
  When a channel is gated out, the update uses that strut's single-channel
  steady gain ``K_j = P⁻ H_jᵀ / S_jj`` of the remaining channel: an
  approximation that holds while rejections are rare (they are flagged).

:class:`BankModel` is the model discretised for one time step; the filters
discretise every step exactly with its own length (van Loan), so
:func:`bank_model` caches one per distinct step, rounded by
:func:`hexapod.edge_rules.step_key` (to 1e-6 of it: a 1 ms step known to 1 ns;
the position error of that rounding is below 1 nm at 1 m/s).

Each channel is gated on its own NIS ``y_j² / S_jj`` (χ²₁). After
``max_rejections`` consecutive rejected encoder readings on a strut the next
one is taken as a real step, not a spike: that strut's filter restarts from
it (:func:`restart_states`: position = encoder, offsets zero, a prior wide on
the motion), and the sample is flagged.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from estimation.filters.kalman import innovation, update
from estimation.filters.models import StateSpaceModel, StrutModelSpec, strut_model
from estimation.filters.steady_state import steady_state
from hexapod.edge_rules.time_base import DT_RESOLUTION, step_key

#: Filter modes of the bank.
FILTER_MODES: tuple[str, ...] = ("full", "steady")


@dataclass(frozen=True, eq=False)
class BankModel:
    """Six strut models discretised for one step ``dt``, stacked over the struts.

    Attributes
    ----------
    F, Q
        ``(6, n, n)`` transition and process noise over ``dt``.
    H, R
        ``(6, 2, n)`` measurement rows (encoder, accelerometer), ``(6, 2, 2)`` noise.
    C
        ``(6, 2, n)`` output rows: strut-end position and velocity.
    steady
        Steady mode only: gains ``K`` ``(6, n, 2)``, ``K_single`` ``(6, n, 2)``
        (column ``j``: the gain of channel ``j`` alone), ``S`` ``(6, 2, 2)``, its
        inverse and diagonal, ``P`` ``(6, n, n)`` and the length variances ``(6,)``.
    """

    dt: float
    state_names: tuple[str, ...]
    F: np.ndarray
    Q: np.ndarray
    H: np.ndarray
    R: np.ndarray
    C: np.ndarray
    K: np.ndarray | None = None
    K_single: np.ndarray | None = None
    S: np.ndarray | None = None
    S_inv: np.ndarray | None = None
    S_diag: np.ndarray | None = None
    P_steady: np.ndarray | None = None
    steady_variances: np.ndarray | None = None

    @property
    def n(self) -> int:
        """Number of states per strut."""
        return len(self.state_names)

    @property
    def mode(self) -> str:
        """``"full"`` or ``"steady"``."""
        return "full" if self.K is None else "steady"


@functools.lru_cache(maxsize=4096)
def _models(filters: tuple[StrutModelSpec, ...], dt: float) -> tuple[StateSpaceModel, ...]:
    # Equal specs share one discretisation (the common case: one model for six).
    unique = {spec: strut_model(spec, dt) for spec in dict.fromkeys(filters)}
    return tuple(unique[spec] for spec in filters)


@functools.lru_cache(maxsize=4096)
def bank_model(filters: tuple[StrutModelSpec, ...], dt: float, mode: str = "full") -> BankModel:
    """The six strut models of ``filters`` discretised for ``dt`` [s] (rounded by :func:`step_key`)."""
    models = _models(filters, step_key(dt))
    stack = {k: np.stack([getattr(m, k) for m in models]) for k in ("F", "Q", "H", "R")}
    C = np.stack([m.C[:2] for m in models])
    for array in (*stack.values(), C):
        array.setflags(write=False)
    if mode == "full":
        return BankModel(dt=models[0].dt, state_names=models[0].state_names, C=C, **stack)
    gains = [steady_state(m) for m in models]
    K = np.stack([g.K for g in gains])
    S = np.stack([g.S for g in gains])
    P_prior = np.stack([g.P_prior for g in gains])
    S_diag = np.diagonal(S, axis1=-2, axis2=-1).copy()
    K_single = (P_prior @ np.swapaxes(stack["H"], -1, -2)) / S_diag[:, None, :]
    P = np.stack([g.P for g in gains])
    c = C[:, 0]
    variances = np.einsum("ij,ijk,ik->i", c, P, c)
    return BankModel(dt=models[0].dt, state_names=models[0].state_names, C=C, K=K,
                     K_single=K_single, S=S, S_inv=np.linalg.inv(S), S_diag=S_diag, P_steady=P,
                     steady_variances=variances, **stack)


def held_covariance_model(model: BankModel, P_prior: np.ndarray, P: np.ndarray) -> BankModel:
    """``model`` (full mode) run with the covariance held: its gains at ``P_prior``, ``P``.

    A full filter whose covariance has converged for one step length runs
    the steady-mode update with the gain ``K = P⁻Hᵀ S⁻¹`` of that covariance
    (``P⁻``, ``P`` ``(6, n, n)``, the prediction and posterior it holds).
    """
    Ht = np.swapaxes(model.H, -1, -2)
    S = model.H @ P_prior @ Ht + model.R
    S_inv = np.linalg.inv(S)
    c = model.C[:, 0]
    return BankModel(dt=model.dt, state_names=model.state_names, F=model.F, Q=model.Q,
                     H=model.H, R=model.R, C=model.C, K=P_prior @ Ht @ S_inv, S=S,
                     S_inv=S_inv, S_diag=np.diagonal(S, axis1=-2, axis2=-1).copy(),
                     P_steady=P.copy(), steady_variances=np.einsum("ij,ijk,ik->i", c, P, c))


def bank_predict(model: BankModel, x: np.ndarray, P: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Advance the six filters by ``model.dt``: ``(x⁻, P⁻)``, ``(6, n)`` and ``(6, n, n)``."""
    x = np.matmul(model.F, x[:, :, None])[:, :, 0]
    if model.K is not None:
        return x, P
    return x, model.F @ P @ np.swapaxes(model.F, -1, -2) + model.Q


@dataclass(frozen=True, eq=False)
class BankUpdate:
    """The outcome of one update of the six filters.

    Attributes
    ----------
    x, P
        Posterior ``(6, n)``, ``(6, n, n)``.
    use, rejected
        ``(6, 2)`` channels used and gated out.
    resync
        ``(6,)`` struts restarted on their encoder after a run of rejections.
    nis
        ``(6,)`` NIS of the used channels (χ² with ``use.sum(1)`` dof).
    nis_channel, y, S_diag
        ``(6, 2)`` per-channel NIS ``y_j²/S_jj``, innovations, their variances
        (before the gate: what the consistency monitor watches).
    rejections
        ``(6,)`` consecutive encoder rejections after this update.
    """

    x: np.ndarray
    P: np.ndarray
    use: np.ndarray
    rejected: np.ndarray
    resync: np.ndarray
    nis: np.ndarray
    nis_channel: np.ndarray
    y: np.ndarray
    S_diag: np.ndarray
    rejections: np.ndarray


#: States a restart sets to zero: the nut offset and the deflection (and their rates).
_RESET_ON_RESTART = ("e", "e_dot", "d", "d_dot")


def restart_states(model: BankModel, x: np.ndarray, encoders: np.ndarray, mask: np.ndarray
                   ) -> np.ndarray:
    """``x`` ``(6, n)`` with the struts of ``mask`` restarted on their ``encoders`` [m].

    The motor side jumps to the encoder and the nut offset and deflection to
    zero; velocity, acceleration, bias and the sensor's states are kept: the
    restart prior (:attr:`StepContext.P_restart`) is wide on the motion, so
    they need not be right, and the strut may well be moving.
    """
    x = x.copy()
    names = model.state_names
    x[mask, names.index("x_m")] = encoders[mask]
    for name in _RESET_ON_RESTART:
        x[mask, names.index(name)] = 0.0
    return x


def bank_update(
    model: BankModel, x: np.ndarray, P: np.ndarray, z: np.ndarray, *, accel_ok: np.ndarray,
    gate: float, rejections: np.ndarray, max_rejections: int, P0: np.ndarray,
    r_accel_factor: np.ndarray | None = None, encoder_gate: np.ndarray | None = None,
) -> BankUpdate:
    """Update the six filters with ``z`` ``(6, 2)`` = (encoder [m], corrected accel [m/s²]).

    Parameters
    ----------
    accel_ok
        ``(6,)`` False where the accelerometer is not to be used (saturated, faulty).
    gate
        NIS threshold of one channel.
    rejections
        ``(6,)`` consecutive encoder rejections before this update.
    max_rejections
        After this many the encoder is re-accepted and the strut restarts on it.
    P0
        ``(6, n, n)`` prior covariance of a restart (wide on the motion).
    r_accel_factor
        ``(6,)`` factor >= 1 on the accelerometer's measurement variance (the
        consistency monitor's de-weighting; full mode only), or None.
    encoder_gate
        ``(6,)`` False where the encoder must not be gated (the model is
        known to be wrong: the encoder is the trusted sensor), or None.
    """
    R = model.R
    if r_accel_factor is not None and model.K is None:
        R = R.copy()
        R[:, 1, 1] *= r_accel_factor
    if model.K is not None:
        y = z - np.matmul(model.H, x[:, :, None])[:, :, 0]
        S_diag = model.S_diag
    else:
        y, S = innovation(x, P, z, model.H, R)
        S_diag = np.diagonal(S, axis1=-2, axis2=-1)
    nis_ch = y * y / S_diag
    rejected = nis_ch > gate
    if encoder_gate is not None:
        rejected[:, 0] &= encoder_gate
    rejections = np.where(rejected[:, 0], rejections + 1, 0)
    resync = rejections > max_rejections
    if resync.any():
        rejected[:, 0] &= ~resync
        rejections = np.where(resync, 0, rejections)
        x = restart_states(model, x, z[:, 0], resync)
        if model.K is None:
            P = P.copy()
            P[resync] = P0[resync]
            y, S = innovation(x, P, z, model.H, R)
        else:
            y = z - np.matmul(model.H, x[:, :, None])[:, :, 0]
    use = ~rejected
    use[:, 1] &= accel_ok
    all_used = bool(use.all())
    if model.K is not None:
        gain = model.K if all_used else np.where(use.all(axis=1)[:, None, None], model.K,
                                                 model.K_single * use[:, None, :])
        y_used = y if all_used else np.where(use, y, 0.0)
        x = x + np.matmul(gain, y_used[:, :, None])[:, :, 0]
        S = model.S
    else:
        x, P, y, S = update(x, P, z, model.H, R, use=None if all_used else use)
    if all_used:
        nis = np.einsum("si,si->s", y, np.linalg.solve(S, y[..., None])[..., 0])
    else:
        y_used = np.where(use, y, 0.0)
        S_used = np.where(use[:, :, None] & use[:, None, :], S, np.eye(2))
        nis = np.einsum("si,si->s", y_used, np.linalg.solve(S_used, y_used[..., None])[..., 0])
    return BankUpdate(x=x, P=P, use=use, rejected=rejected, resync=resync, nis=nis,
                      nis_channel=nis_ch, y=y, S_diag=S_diag, rejections=rejections)


def bank_lengths(model: BankModel, x: np.ndarray) -> np.ndarray:
    """``(6,)`` strut-end lengths [m] of states ``x`` ``(6, n)``."""
    return (model.C[:, 0] * x).sum(axis=1)


def bank_rates(model: BankModel, x: np.ndarray) -> np.ndarray:
    """``(6,)`` strut-end rates [m/s] of states ``x`` ``(6, n)``."""
    return (model.C[:, 1] * x).sum(axis=1)


def bank_length_variances(model: BankModel, P: np.ndarray) -> np.ndarray:
    """``(6,)`` variances of the strut-end lengths [m²] (steady mode: the DARE ones)."""
    if model.steady_variances is not None:
        return model.steady_variances
    c = model.C[:, 0]
    return np.einsum("ij,ijk,ik->i", c, P, c)


__all__ = [
    "DT_RESOLUTION",
    "FILTER_MODES",
    "BankModel",
    "BankUpdate",
    "bank_length_variances",
    "bank_lengths",
    "bank_model",
    "bank_predict",
    "bank_rates",
    "bank_update",
    "restart_states",
    "step_key",
]
