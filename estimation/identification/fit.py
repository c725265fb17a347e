"""Maximum-likelihood (prediction-error) fit of the strut model's parameters.

The fitted parameters are those of :class:`~estimation.filters.StrutModelSpec`
that the data can inform (:data:`FITTED`); the encoder variance comes from
its resolution and the nut damping and bias random walk stay as given. The
search runs in log-parameters inside bounds (every parameter is a positive
scale), maximising the steady-state innovation log-likelihood
(:mod:`estimation.identification.likelihood`):

1. a scan of the mode frequency over the band the sample rate can resolve,
   the other parameters at their start values, plus the frequency-response
   guess, so the local search starts on the right hill;
2. L-BFGS-B from the best start (finite-difference gradients);
3. the curvature at the optimum: a forward-difference Hessian of the
   log-likelihood in log-parameters, whose inverse gives each parameter's
   std (Cramér–Rao; optimistic when the noise is not white).

The nut offset and the mode are both second-order processes between the
encoder and the accelerometer, and a heavily damped mode is as well told by
a nut process of corner near it (damping 0.4) plus a spurious light mode
elsewhere. The nut's corner is therefore searched as a ratio ``>= 1`` to the
mode frequency: the nut process stands for the screw's lead error and play,
a stiff, broadband offset, and the mode for the first structural resonance.
Its std (in the ratio's log) is reported for the corner.

What the fit returns is the model the filter predicts best with, which is
not always the structure's: the damping comes out lighter than the
structure's when the model lacks something the data hold (the benchmark's
twin: about 0.005 for true dampings of 0.01-0.08, while the fused error stays
within 10 % of the one with the true damping), and a mode above the
accelerometer's own bandwidth, or one the motion barely reaches, is placed
where the sensor and the drive show most dynamics. The curvature std says
how well the likelihood pins the value, not how far that can be from the
structure.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace

import numpy as np
from scipy.optimize import minimize

from estimation.errors import EstimationError
from estimation.filters.models import StrutModelSpec
from estimation.identification.likelihood import innovation_log_likelihood

__all__ = ["FITTED", "FitResult", "fit_spec", "parameter_bounds"]

#: StrutModelSpec fields the likelihood fit estimates.
FITTED = ("mode_frequency_hz", "mode_damping", "q_jerk", "q_mode", "nut_std_m",
          "nut_frequency_hz")


@dataclass(frozen=True)
class FitResult:
    """Outcome of :func:`fit_spec`.

    Attributes
    ----------
    spec
        The maximum-likelihood spec.
    log_likelihood
        Its log-likelihood (steady-state innovations, nats).
    log_std
        Std of each :data:`FITTED` parameter's natural log (inf where the
        curvature says the data do not constrain it).
    scan_hz, scan_ll
        The frequency scan: ``(S,)`` frequencies [Hz] and log-likelihoods.
    evaluations
        Number of likelihood evaluations.
    """

    spec: StrutModelSpec
    log_likelihood: float
    log_std: Mapping[str, float]
    scan_hz: np.ndarray
    scan_ll: np.ndarray
    evaluations: int


def parameter_bounds(dt: float) -> dict[str, tuple[float, float]]:
    """Search bounds of each :data:`FITTED` parameter (SI units) at sample period ``dt`` [s].

    Wide enough for any strut a 1 kHz-class recording describes; the mode
    and nut frequencies stop at 0.45 × the sample rate, where a sampled
    record stops resolving them.
    """
    nyquist = 0.5 / dt
    return {"mode_frequency_hz": (2.0, 0.9 * nyquist), "mode_damping": (0.002, 0.7),
            "q_jerk": (1e-3, 1e7), "q_mode": (1e-12, 1e2),
            "nut_std_m": (1e-9, 1e-3), "nut_frequency_hz": (5.0, 0.9 * nyquist)}


#: Damping ratios of the start scan (light, heavy).
SCAN_DAMPING = (0.005, 0.04)


class _Objective:
    """Negative mean log-likelihood of log-parameters; counts its calls."""

    def __init__(self, base: StrutModelSpec, dt: float, z: np.ndarray, skip: int,
                 fitted: tuple[str, ...] = FITTED) -> None:
        self.base, self.dt, self.z, self.skip = base, dt, z, skip
        self.fitted = fitted
        self.calls = 0
        self.n = z.shape[0] - skip
        self.nut_max_hz = parameter_bounds(dt)["nut_frequency_hz"][1]

    def spec(self, theta: np.ndarray) -> StrutModelSpec:
        return replace(self.base, **_values(theta, self.nut_max_hz, self.fitted,
                                            self.base.mode_frequency_hz))

    def log_likelihood(self, theta: np.ndarray) -> float:
        self.calls += 1
        try:
            return innovation_log_likelihood(self.spec(theta), self.dt, self.z, skip=self.skip)
        except (EstimationError, np.linalg.LinAlgError, ValueError):
            return -np.inf

    def __call__(self, theta: np.ndarray) -> float:
        ll = self.log_likelihood(theta)
        return -ll / self.n if np.isfinite(ll) else 1e30


def _values(theta: np.ndarray, nut_max_hz: float, fitted: tuple[str, ...] = FITTED,
            mode_frequency_hz: float = np.nan) -> dict[str, float]:
    values = {k: float(np.exp(v)) for k, v in zip(fitted, theta, strict=True)}
    if "nut_frequency_hz" in values:
        # The nut's corner is searched as a ratio >= 1 to the mode (see the module notes).
        mode = values.get("mode_frequency_hz", mode_frequency_hz)
        values["nut_frequency_hz"] = min(mode * values["nut_frequency_hz"], nut_max_hz)
    return values


def _theta(spec: StrutModelSpec, bounds: dict[str, tuple[float, float]],
           fitted: tuple[str, ...] = FITTED) -> np.ndarray:
    theta = np.array([np.log(np.clip(getattr(spec, k), *bounds[k])) for k in fitted])
    if "nut_frequency_hz" in fitted:
        theta[fitted.index("nut_frequency_hz")] = max(
            np.log(spec.nut_frequency_hz / spec.mode_frequency_hz), 0.0)
    return theta


def _hessian(fun: _Objective, theta: np.ndarray, f0: float, h: float) -> np.ndarray:
    # Forward differences: n(n+1)/2 + n evaluations instead of 2n² for central ones.
    n = theta.size
    step = np.eye(n) * h
    f_i = np.array([fun(theta + step[i]) for i in range(n)])
    H = np.empty((n, n))
    for i in range(n):
        for j in range(i, n):
            H[i, j] = H[j, i] = (fun(theta + step[i] + step[j]) - f_i[i] - f_i[j] + f0) / h**2
    return H * fun.n


def fit_spec(start: StrutModelSpec, dt: float, z: np.ndarray, *,
             frequency_guesses: tuple[float, ...] = (), skip: int = 50,
             n_scan: int = 16, max_evaluations: int = 300,
             known: tuple[str, ...] = (),
             mode_range_hz: tuple[float, float] | None = None) -> FitResult:
    """Fit :data:`FITTED` of ``start`` to ``z`` ``(N, 2)`` = ``[encoder - encoder[0], accel - bias]``.

    Parameters
    ----------
    start
        Start values (the fields not fitted are kept).
    known
        Fields of :data:`FITTED` held at their ``start`` values (told by the
        model file, e.g. the nut process, or the mode the frequency response
        shows); with the mode's frequency held there is no frequency scan.
    dt
        Sample period [s].
    frequency_guesses
        Extra mode-frequency starts [Hz] (e.g. the frequency-response peak).
    skip
        Samples left out of the likelihood while the filter settles.
    n_scan
        Points of the log-spaced frequency scan.
    max_evaluations
        Cap on the likelihood evaluations of the local search.
    mode_range_hz
        ``(low, high)`` bounds of the mode frequency [Hz], inside
        :func:`parameter_bounds`' (default those).
    """
    bounds = parameter_bounds(dt)
    if mode_range_hz is not None:
        lo_b, hi_b = bounds["mode_frequency_hz"]
        lo_r, hi_r = max(mode_range_hz[0], lo_b), min(mode_range_hz[1], hi_b)
        if not lo_r < hi_r:
            raise EstimationError(f"mode_range_hz: {mode_range_hz!r}; expected an interval inside "
                                  f"[{lo_b:.3g}, {hi_b:.3g}] Hz at this sample rate")
        bounds["mode_frequency_hz"] = (lo_r, hi_r)
    fitted = tuple(k for k in FITTED if k not in known)
    fun = _Objective(start, dt, z, skip, fitted)
    theta0 = _theta(start, bounds, fitted)
    lo_f, hi_f = bounds["mode_frequency_hz"]
    scan_hz = np.geomspace(max(lo_f, 5.0), hi_f, n_scan)
    candidates = np.concatenate([scan_hz, np.asarray(frequency_guesses, dtype=float)])
    scan_ll = np.full(candidates.size, -np.inf)
    if "mode_frequency_hz" in fitted:
        scan = np.full((candidates.size, len(SCAN_DAMPING)), -np.inf)
        i_f, i_z = fitted.index("mode_frequency_hz"), fitted.index("mode_damping")
        for i, f in enumerate(candidates):
            for j, zeta in enumerate(SCAN_DAMPING):
                theta = theta0.copy()
                theta[i_f], theta[i_z] = np.log(np.clip(f, lo_f, hi_f)), np.log(zeta)
                scan[i, j] = fun.log_likelihood(theta)
        if not np.isfinite(scan).any():
            raise EstimationError("identification: no mode frequency in "
                                  f"[{scan_hz[0]:.3g}, {hi_f:.3g}] Hz gives a finite likelihood")
        i, j = np.unravel_index(int(np.argmax(scan)), scan.shape)
        theta0[i_f] = np.log(np.clip(candidates[i], lo_f, hi_f))
        theta0[i_z] = np.log(SCAN_DAMPING[j])
        scan_ll = scan.max(axis=1)
    box = [(np.log(bounds[k][0]), np.log(bounds[k][1])) for k in fitted]
    if "nut_frequency_hz" in fitted:
        box[fitted.index("nut_frequency_hz")] = (0.0, np.log(bounds["nut_frequency_hz"][1] / lo_f))
    theta0 = np.clip(theta0, [b[0] for b in box], [b[1] for b in box])
    res = minimize(fun, theta0, method="L-BFGS-B", bounds=box,
                   options={"maxfun": max_evaluations, "eps": 1e-5, "ftol": 1e-8})
    theta = np.clip(res.x, [b[0] for b in box], [b[1] for b in box])
    f0 = fun(theta)
    H = _hessian(fun, theta, f0, 1e-3)
    lo, hi = np.array(box).T
    at_bound = (theta - lo < 0.02) | (hi - theta < 0.02)
    log_std = dict(zip(fitted, _std_from_hessian(H, at_bound), strict=True))
    log_std.update({k: np.inf for k in known})
    return FitResult(spec=fun.spec(theta), log_likelihood=-f0 * fun.n, log_std=log_std,
                     scan_hz=candidates, scan_ll=scan_ll, evaluations=fun.calls)


def _std_from_hessian(H: np.ndarray, fixed: np.ndarray) -> np.ndarray:
    """Std of each log-parameter from the Hessian ``H`` of the negative log-likelihood.

    Parameters at a search bound (``fixed``) or without curvature are held
    fixed and get ``inf``; the others get the marginal std of the inverse of
    their block, or, if that block is not positive definite (a ridge), the
    conditional ``1 / sqrt(H_ii)``, which is optimistic.
    """
    H = 0.5 * (H + H.T)
    diag = np.diagonal(H)
    free = ~fixed & (diag > 1e-9 * max(float(np.abs(diag).max()), 1e-300))
    std = np.full(diag.shape, np.inf)
    if not free.any():
        return std
    block = H[np.ix_(free, free)]
    if np.all(np.linalg.eigvalsh(block) > 0):
        std[free] = np.sqrt(np.diagonal(np.linalg.inv(block)))
    else:
        std[free] = 1.0 / np.sqrt(diag[free])
    return std
