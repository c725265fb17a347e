"""Model-consistency monitor of a strut filter: windowed NIS, whiteness, de-weighting.

Per channel ``j`` (encoder, accelerometer) and strut, from the normalised
innovation ``u = y / √S`` of each sample:

* the windowed NIS ``m_j``: an exponential average of ``u²`` over
  ``window_s`` (weight ``α = dt / window_s``), whose consistent value is 1,
  each sample clipped at the χ²(1) quantile of ``probability`` (an outlier is
  the gate's business; a wrong model keeps many samples high);
* the windowed autocorrelation ``ρ_jl`` of ``u`` at lags ``l = 1..max_lag``
  (the exponential form of :func:`~estimation.consistency.innovation_whiteness`).

For white Gaussian ``u`` the average has ``ν = (2 - α)/α`` equivalent χ²
degrees of freedom; correlated innovations carry fewer independent samples,
``ν_eff = ν / (1 + 2 Σ_l ρ_jl²)`` (``u²`` has autocorrelation ``ρ²``), and the
channel is inconsistent when ``m_j`` exceeds the one-sided
:func:`~estimation.consistency.chi2_upper` bound of ``ν_eff`` runs at
``probability``. So the whiteness test widens the bound for a coloured but
correct model (a real accelerometer's vibration noise is not white) instead
of raising false alarms; with ``whiteness_limit`` set, a mean ``|ρ|`` above it
also counts as a mismatch.

While any channel is inconsistent the log of the accelerometer's
variance factor rises at up to ``rise_per_s`` (the full rate once the
windowed NIS is twice its bound, proportionally to ``log2(m/bound)`` below,
at least 5 % of it); otherwise it relaxes at ``relax_per_s``; the factor
stays in ``[1, max_inflation]`` and ``mismatch`` is raised while it is
above 1. The NIS fed in must use the *nominal* measurement variance: a
monitor judging innovations against its own inflated variance would talk
itself out of the mismatch.

During a mismatch the encoder (the trusted sensor) may be gated out for at
most ``max_encoder_gated`` samples in a row: ``do_not_gate_encoder`` says
so, which stops a cascade where a wrong model gates the encoder, drifts, and
gates it again.

All functions are pure and batched over leading strut axes ``(...)``.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike
from scipy.signal import lfilter

from estimation.consistency.bounds import chi2_upper
from estimation.errors import ConfigError, DataError

__all__ = ["MonitorSpec", "MonitorState", "monitor_init", "monitor_run", "monitor_step"]


@dataclass(frozen=True)
class MonitorSpec:
    """Tuning of :func:`monitor_step` (SI units).

    Attributes
    ----------
    window_s
        Averaging time of the windowed NIS and autocorrelation [s].
    probability
        Probability that a consistent channel stays below its bound.
    max_lag
        Lags ``1..max_lag`` [samples] of the autocorrelation.
    max_inflation
        Largest factor on the accelerometer variance.
    rise_per_s, relax_per_s
        Rates of the factor's logarithm [1/s] while inconsistent / consistent.
    max_encoder_gated
        Consecutive encoder gates allowed during a mismatch [samples].
    whiteness_limit
        Optional mean ``|ρ|`` above which a channel counts as inconsistent;
        None (default) uses whiteness only to widen the NIS bound.
    """

    window_s: float = 0.25
    probability: float = 0.9973
    max_lag: int = 10
    max_inflation: float = 1e4
    rise_per_s: float = 200.0
    relax_per_s: float = 10.0
    max_encoder_gated: int = 3
    whiteness_limit: float | None = None

    def __post_init__(self) -> None:
        for name in ("window_s", "rise_per_s", "relax_per_s"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ConfigError(f"MonitorSpec.{name}: {value!r}; expected a finite number > 0")
        if not 0.0 < self.probability < 1.0:
            raise ConfigError(f"MonitorSpec.probability: {self.probability!r}; expected in (0, 1)")
        if not (isinstance(self.max_lag, int) and 1 <= self.max_lag <= 50):
            raise ConfigError(f"MonitorSpec.max_lag: {self.max_lag!r}; expected an integer 1..50")
        if not (math.isfinite(self.max_inflation) and self.max_inflation > 1):
            raise ConfigError(f"MonitorSpec.max_inflation: {self.max_inflation!r}; expected > 1")
        if not (isinstance(self.max_encoder_gated, int) and self.max_encoder_gated >= 1):
            raise ConfigError(f"MonitorSpec.max_encoder_gated: {self.max_encoder_gated!r}; "
                              "expected an integer >= 1")
        if self.whiteness_limit is not None and not 0.0 < self.whiteness_limit < 1.0:
            raise ConfigError(f"MonitorSpec.whiteness_limit: {self.whiteness_limit!r}; "
                              "expected None or in (0, 1)")


@dataclass(frozen=True, eq=False)
class MonitorState:
    """Explicit state of :func:`monitor_step` (arrays over struts ``(...)``).

    Attributes
    ----------
    alpha
        Weight of a new sample in the windowed averages.
    bounds
        ``(n,)`` χ² upper bound of the windowed NIS for ``1..n`` equivalent runs.
    mean_u2
        Windowed NIS ``(..., 2)``.
    mean_lag
        Windowed ``u_k u_{k-l}`` ``(..., 2, L)``.
    history
        Last ``L`` normalised innovations ``(..., 2, L)`` (newest first).
    log_factor
        Log of the accelerometer variance factor ``(...)``.
    encoder_gated_run
        Consecutive encoder gates so far ``(...)``.
    """

    alpha: float
    bounds: np.ndarray
    mean_u2: np.ndarray
    mean_lag: np.ndarray
    history: np.ndarray
    log_factor: np.ndarray
    encoder_gated_run: np.ndarray


def monitor_init(spec: MonitorSpec, dt: float, shape: tuple[int, ...] = ()) -> MonitorState:
    """State before the first sample, at sample period ``dt`` [s], for struts of ``shape``."""
    if not (math.isfinite(dt) and 0 < dt < spec.window_s):
        raise ConfigError(f"dt: {dt!r}; expected a sample period in (0, window_s = "
                          f"{spec.window_s}) s")
    alpha = dt / spec.window_s
    nu = int((2 - alpha) / alpha)
    bounds = _bounds(nu, spec.probability)
    L = spec.max_lag
    return MonitorState(alpha=alpha, bounds=bounds, mean_u2=np.ones((*shape, 2)),
                        mean_lag=np.zeros((*shape, 2, L)), history=np.zeros((*shape, 2, L)),
                        log_factor=np.zeros(shape), encoder_gated_run=np.zeros(shape, dtype=np.int64))


@functools.lru_cache(maxsize=64)
def _bounds(nu: int, probability: float) -> np.ndarray:
    # (a χ² quantile costs ~40 µs: a stream's every restart of the monitor asked for them again)
    bounds = np.array([chi2_upper(1, n_runs=n, confidence=probability) for n in range(1, nu + 1)])
    bounds.setflags(write=False)
    return bounds


def _autocorrelation(mean_lag: np.ndarray, mean_u2: np.ndarray) -> np.ndarray:
    return np.minimum(np.maximum(mean_lag / np.maximum(mean_u2[..., None], 1e-300), -1.0), 1.0)


def _bound(bounds: np.ndarray, rho: np.ndarray) -> np.ndarray:
    nu_eff = bounds.size / (1.0 + 2.0 * np.sum(rho * rho, axis=-1))
    return bounds[np.minimum(np.maximum(nu_eff.astype(np.int64), 1), bounds.size) - 1]


def nis_bound(state: MonitorState) -> np.ndarray:
    """Bound ``(..., 2)`` of the windowed NIS, widened by the measured autocorrelation."""
    return _bound(state.bounds, _autocorrelation(state.mean_lag, state.mean_u2))


def monitor_step(spec: MonitorSpec, state: MonitorState, nis_channels: ArrayLike,
                 innovations: ArrayLike, S_diag: ArrayLike, *,
                 encoder_gate_wanted: ArrayLike | None = None
                 ) -> tuple[MonitorState, np.ndarray, np.ndarray, np.ndarray]:
    """Advance the monitor by one sample.

    Parameters
    ----------
    spec, state
        Tuning and the state after the previous sample.
    nis_channels
        ``(..., 2)`` per-channel NIS ``y²/S`` against the nominal variance
        (NaN: channel not measured this sample; it is left out).
    innovations, S_diag
        ``(..., 2)`` innovations [m, m/s²] and their nominal variances.
    encoder_gate_wanted
        ``(...)`` True where the caller's gate would reject the encoder now.

    Returns
    -------
    state, mismatch, r_accel_factor, do_not_gate_encoder
        New state; ``(...)`` bool model mismatch; ``(...)`` factor >= 1 on the
        accelerometer variance; ``(...)`` bool: use the encoder even if gated.
    """
    nis_v = np.asarray(nis_channels, dtype=float)
    y = np.asarray(innovations, dtype=float)
    S = np.asarray(S_diag, dtype=float)
    shape = state.mean_u2.shape
    if nis_v.shape != shape or y.shape != shape or S.shape != shape:
        raise DataError(f"nis_channels, innovations, S_diag: shapes {nis_v.shape}, {y.shape}, "
                        f"{S.shape}; expected {shape}")
    if np.any(S[np.isfinite(nis_v)] <= 0):
        raise DataError("S_diag: a variance <= 0 on a measured channel; expected > 0")
    seen = np.isfinite(nis_v) & np.isfinite(y)
    a = state.alpha
    if seen.all():
        u = y / np.sqrt(S)
        # Winsorised at the scalar χ² quantile of ``probability``: one outlier (the
        # gate's business) moves the average by at most α·9, a wrong model keeps it up.
        mean_u2 = (1 - a) * state.mean_u2 + a * np.minimum(nis_v, state.bounds[0])
        mean_lag = (1 - a) * state.mean_lag + a * u[..., None] * state.history
        history = np.concatenate([u[..., None], state.history[..., :-1]], axis=-1)
    else:
        u = np.where(seen, y / np.sqrt(np.where(seen, S, 1.0)), 0.0)
        clipped = np.minimum(np.where(seen, nis_v, 0.0), state.bounds[0])
        mean_u2 = np.where(seen, (1 - a) * state.mean_u2 + a * clipped, state.mean_u2)
        s3 = seen[..., None]
        mean_lag = np.where(s3, (1 - a) * state.mean_lag + a * u[..., None] * state.history,
                            state.mean_lag)
        history = np.where(s3, np.concatenate([u[..., None], state.history[..., :-1]], axis=-1),
                           state.history)
    rho = _autocorrelation(mean_lag, mean_u2)
    bound = _bound(state.bounds, rho)
    bad = mean_u2 > bound
    if spec.whiteness_limit is not None:
        bad |= np.mean(np.abs(rho), axis=-1) > spec.whiteness_limit
    # Rise at full rate once a channel is at twice its bound, proportionally below: a
    # consistent filter's rare, marginal crossings then cost little de-weighting.
    excess = np.max(np.log(np.maximum(mean_u2 / bound, 1e-300)), axis=-1) / math.log(2.0)
    rate = np.where(np.any(bad, axis=-1), spec.rise_per_s * np.minimum(np.maximum(excess, 0.05), 1.0),
                    -spec.relax_per_s)
    log_f = np.minimum(np.maximum(state.log_factor + rate * (a * spec.window_s), 0.0),
                       math.log(spec.max_inflation))
    mismatch = log_f > 0.0
    wanted = (np.zeros(shape[:-1], dtype=bool) if encoder_gate_wanted is None
              else np.broadcast_to(np.asarray(encoder_gate_wanted, dtype=bool), shape[:-1]))
    no_gate = mismatch & wanted & (state.encoder_gated_run >= spec.max_encoder_gated)
    run = np.where(wanted & ~no_gate, state.encoder_gated_run + 1, 0)
    new = MonitorState(alpha=a, bounds=state.bounds, mean_u2=mean_u2, mean_lag=mean_lag,
                       history=history, log_factor=log_f, encoder_gated_run=run)
    return new, mismatch, np.exp(log_f), no_gate


def monitor_run(spec: MonitorSpec, state: MonitorState, nis_channels: np.ndarray,
                innovations: np.ndarray, S_diag: np.ndarray) -> tuple[MonitorState, int]:
    """:func:`monitor_step` over ``J`` samples at once, up to the first inconsistent one.

    For a consistent stretch, as a batch scan sees it: every channel measured,
    no encoder gate wanted, and no strut in mismatch before (``log_factor`` 0).
    The windowed averages are first-order recursions, run by ``lfilter``
    (the same operations, in the same order, as the step's: the same bits); the state then
    stays free of mismatch until the first sample where a channel exceeds its
    bound.

    Parameters
    ----------
    nis_channels, innovations, S_diag
        ``(J, ..., 2)``, as :func:`monitor_step` takes them one sample at a time.

    Returns
    -------
    state, first
        The state after the samples before ``first`` — the first sample
        :func:`monitor_step` would find inconsistent (not taken), or ``J`` when none is.
    """
    if np.any(state.log_factor != 0.0):
        raise DataError("state.log_factor: not 0; monitor_run takes consistent stretches only")
    nis_v, y, S = (np.asarray(v, dtype=float) for v in (nis_channels, innovations, S_diag))
    J, L, a = nis_v.shape[0], state.history.shape[-1], state.alpha
    if J == 0:
        return state, 0
    u = y / np.sqrt(S)
    ab = ([a], [1.0, -(1.0 - a)])
    clipped = np.minimum(nis_v, state.bounds[0])
    mean_u2 = lfilter(*ab, clipped, axis=0, zi=((1 - a) * state.mean_u2)[None])[0]
    # seq[L + j] = u_j, seq[L - 1 - l] = the state's history[l] (newest first)
    seq = np.concatenate([np.moveaxis(state.history[..., ::-1], -1, 0), u], axis=0)
    # (a·u)·h, grouped as monitor_step groups it
    lagged = np.stack([(a * u) * seq[L - 1 - lag:L - 1 - lag + J] for lag in range(L)], axis=-1)
    mean_lag = lfilter([1.0], ab[1], lagged, axis=0, zi=((1 - a) * state.mean_lag)[None])[0]
    rho = _autocorrelation(mean_lag, mean_u2)
    bad = mean_u2 > _bound(state.bounds, rho)
    if spec.whiteness_limit is not None:
        bad |= np.mean(np.abs(rho), axis=-1) > spec.whiteness_limit
    flat = bad.reshape(J, -1).any(axis=1)
    first = int(np.argmax(flat)) if flat.any() else J
    if first == 0:
        return state, 0
    j = first - 1
    history = np.moveaxis(seq[L + j - np.arange(L)], 0, -1)
    return MonitorState(alpha=a, bounds=state.bounds, mean_u2=mean_u2[j], mean_lag=mean_lag[j],
                        history=history, log_factor=state.log_factor,
                        encoder_gated_run=np.zeros_like(state.encoder_gated_run)), first
