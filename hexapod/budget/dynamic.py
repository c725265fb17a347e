"""Dynamic budget of one strut's fusion filter: position-error PSD per noise source and cumulative RMS.

With the steady-state gain ``K`` (:func:`estimation.filters.steady_state.steady_state`)
the filtered error ``e = x - x_hat`` obeys

    e[k+1] = A e[k] + (I - K H) w[k] - K v[k+1],     A = (I - K H) F,

so each white input (a process-noise component ``w_j`` or a measurement
channel ``v_j``) reaches the output ``y = c e`` (strut-end position) through
``G_j(z) = c (z I - A)^-1 B_j``. Its one-sided position-error PSD is
``S_j(f) = (2 / f_s) G_j Sigma_j G_j^H`` [m^2/Hz] on ``[0, f_s/2]``; the
integral equals the variance ``c P_j c^T`` of the Lyapunov equation
``P_j = A P_j A^T + B_j Sigma_j B_j^T``, and the ``P_j`` add up to the
filter's steady-state ``P`` because the inputs are independent. The
cumulative RMS ``sqrt(int_0^f S df)`` shows which band each source costs.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields, replace

import numpy as np
from scipy.linalg import solve_discrete_lyapunov

from estimation.errors import ConfigError
from estimation.filters.models import StateSpaceModel, StrutModelSpec, strut_model
from estimation.filters.steady_state import SteadyState, steady_state
from estimation.sensors import STANDARD_GRAVITY, AccelerometerSpec, EncoderSpec
from hexapod.budget.sources import AccelerometerGrade, FusedLengthNoise

#: Inputs of :func:`strut_noise_inputs` that belong to the accelerometer.
ACCELEROMETER_INPUTS = ("accelerometer", "accel_bias_walk")


@dataclass(frozen=True, eq=False)
class NoiseInput:
    """A white input of the filter-error recursion: ``B`` ``(n, k)`` and covariance ``(k, k)`` per step."""

    name: str
    B: np.ndarray
    covariance: np.ndarray


def noise_inputs(
    model: StateSpaceModel,
    gain: SteadyState,
    process: Mapping[str, np.ndarray] | None = None,
) -> tuple[NoiseInput, ...]:
    """Measurement channels (one per ``model.measurement_names``) and process components as inputs.

    ``process`` maps names to per-step covariances ``(n, n)`` summing to
    ``model.Q``; by default the whole ``Q`` is one input ``"process"``. ``R``
    must be diagonal (independent channels).
    """
    R = np.asarray(model.R)
    if np.any(np.abs(R - np.diag(np.diag(R))) > 0):
        raise ConfigError("model.R: off-diagonal entries; expected independent measurement channels")
    I_KH = np.eye(model.dim_x) - gain.K @ model.H
    parts = {"process": model.Q} if process is None else dict(process)
    inputs = [NoiseInput(name, I_KH, np.asarray(Q)) for name, Q in parts.items()]
    for j, name in enumerate(model.measurement_names):
        inputs.append(NoiseInput(name, -gain.K[:, [j]], R[[j]][:, [j]]))
    return tuple(inputs)


#: Process-noise parts of ``StrutModelSpec``: input name -> (field, power of the field in ``Q``).
PROCESS_FIELDS: dict[str, tuple[str, int]] = {
    "motion_jerk": ("q_jerk", 1),
    "nut_offset": ("nut_std_m", 2),
    "structural_mode": ("q_mode", 1),
    "accel_bias_walk": ("q_bias", 1),
}


def strut_noise_inputs(
    spec: StrutModelSpec, dt: float, actual: StrutModelSpec | None = None
) -> tuple[StateSpaceModel, SteadyState, tuple[NoiseInput, ...]]:
    """Model, steady-state gain and named inputs of the project's strut filter (``strut_model``).

    The gain comes from the filter's tuning ``spec``; the input covariances
    from ``actual`` (default ``spec``), the noise the sensors and the machine
    really have, which must share ``spec``'s dynamics (same ``F``). The process
    noise splits by the density fields (``PROCESS_FIELDS``, those the spec
    has): ``Q`` is linear in each density, so a part is ``Q(density doubled) -
    Q``; any remainder is ``other_process``. Measurement inputs are
    ``encoder`` and ``accelerometer``.
    """
    model = strut_model(spec, dt)
    gain = steady_state(model)
    actual = spec if actual is None else actual
    truth = strut_model(actual, dt)
    if not np.allclose(truth.F, model.F, rtol=1e-12, atol=0.0):
        raise ConfigError("actual: its dynamics (mode, nut-offset fields) differ from the filter's; "
                          "expected only noise densities and variances to differ")
    present = {f.name for f in fields(actual)}
    process: dict[str, np.ndarray] = {}
    for name, (field, power) in PROCESS_FIELDS.items():
        if field in present:
            doubled = replace(actual, **{field: getattr(actual, field) * 2.0 ** (1.0 / power)})
            process[name] = strut_model(doubled, dt).Q - truth.Q
    rest = truth.Q - sum(process.values(), np.zeros_like(truth.Q))
    if np.max(np.abs(rest)) > 1e-9 * np.max(np.abs(truth.Q)):
        process["other_process"] = rest
    inputs = noise_inputs(truth, gain, process)
    renamed = tuple(replace(i, name="accelerometer") if i.name == "accel" else i for i in inputs)
    return model, gain, renamed


def strut_spec_for_sensors(
    accelerometer: AccelerometerSpec,
    encoder: EncoderSpec,
    rate_hz: float,
    base: StrutModelSpec | None = None,
) -> StrutModelSpec:
    """``base`` with the measurement variances ``r_encoder``, ``r_accel`` of sensor specs at ``rate_hz``.

    ``r_encoder = resolution^2 / 12 + noise^2`` [m^2]; ``r_accel`` [(m/s^2)^2]
    is the white density over the Nyquist band, ``(n g)^2 f_s / 2``, plus the
    vibration-noise variance (treated as white here). Other fields from ``base``.
    """
    if not (math.isfinite(rate_hz) and rate_hz > 0):
        raise ConfigError(f"rate_hz: {rate_hz!r}; expected a finite value > 0 Hz")
    density = accelerometer.noise_density_g_per_sqrt_hz * STANDARD_GRAVITY
    r_accel = density**2 * rate_hz / 2 + (accelerometer.vibration_noise_g * STANDARD_GRAVITY) ** 2
    r_encoder = encoder.resolution_m**2 / 12 + encoder.noise_m**2
    return replace(base or StrutModelSpec(), r_encoder=r_encoder, r_accel=r_accel)


@dataclass(frozen=True, eq=False)
class DynamicBudget:
    """Position-error PSD and variance per noise input of one strut filter.

    Attributes
    ----------
    names : tuple of str
        Input names.
    frequencies_hz : ndarray, shape (F,)
        Increasing grid on ``[0, f_s/2]`` [Hz], linear and logarithmic points merged.
    psd : ndarray, shape (S, F)
        One-sided PSD of the output error per input [m^2/Hz].
    variance : ndarray, shape (S,)
        Exact variance per input from the Lyapunov equation [m^2].
    """

    names: tuple[str, ...]
    frequencies_hz: np.ndarray
    psd: np.ndarray
    variance: np.ndarray

    @property
    def std(self) -> np.ndarray:
        """Standard deviation per input ``(S,)`` [m]."""
        return np.sqrt(self.variance)

    @property
    def total_std(self) -> float:
        """Standard deviation of the output error [m]."""
        return float(np.sqrt(self.variance.sum()))

    @property
    def cumulative_rms(self) -> np.ndarray:
        """``sqrt(int_0^f S df)`` per input ``(S, F)`` [m] (trapezoidal on the grid)."""
        df = np.diff(self.frequencies_hz)
        steps = 0.5 * (self.psd[:, 1:] + self.psd[:, :-1]) * df
        return np.sqrt(np.concatenate([np.zeros((len(self.names), 1)), np.cumsum(steps, axis=1)], axis=1))

    @property
    def total_cumulative_rms(self) -> np.ndarray:
        """Cumulative RMS of the sum of all inputs ``(F,)`` [m]."""
        return np.sqrt(np.sum(self.cumulative_rms**2, axis=0))

    def std_of(self, names: Sequence[str]) -> float:
        """Combined standard deviation of the named inputs [m] (unknown names raise ``ConfigError``)."""
        unknown = set(names) - set(self.names)
        if unknown:
            raise ConfigError(f"inputs: unknown {sorted(unknown)}; expected some of {list(self.names)}")
        return float(np.sqrt(sum(v for n, v in zip(self.names, self.variance, strict=True) if n in names)))


def dynamic_budget(
    model: StateSpaceModel,
    gain: SteadyState,
    inputs: Sequence[NoiseInput],
    *,
    output: str = "position",
    n_frequencies: int = 8192,
) -> DynamicBudget:
    """Position-error PSD per input of a constant-gain filter, on ~``n_frequencies`` points to Nyquist."""
    if n_frequencies < 16:
        raise ConfigError(f"n_frequencies: {n_frequencies}; expected >= 16")
    c = model.output(output)
    A = (np.eye(model.dim_x) - gain.K @ model.H) @ model.F
    fs = 1.0 / model.dt
    # Linear points resolve resonances, log points the slow poles near DC (a bias random walk).
    f = np.unique(np.concatenate([np.linspace(0.0, fs / 2, n_frequencies // 2),
                                  np.geomspace(fs / 2 * 1e-9, fs / 2, n_frequencies - n_frequencies // 2)]))
    z = np.exp(2j * np.pi * f * model.dt)
    # rows c (zI - A)^-1, solved as (zI - A)^T r = c
    lhs = np.swapaxes(z[:, None, None] * np.eye(model.dim_x) - A, -1, -2)
    resolvent_c = np.linalg.solve(lhs, np.broadcast_to(c, (len(f), len(c)))[..., None])[..., 0]
    psd, variance = [], []
    for item in inputs:
        G = resolvent_c @ item.B  # (F, k)
        psd.append((2.0 / fs) * np.real(np.einsum("fi,ij,fj->f", G, item.covariance, G.conj())))
        P = solve_discrete_lyapunov(A, item.B @ item.covariance @ item.B.T, method="bilinear")
        # An input the filter all but ignores (a de-weighted accelerometer) has a
        # variance at round-off level, which the Lyapunov solve may return as -1e-30.
        variance.append(max(float(c @ P @ c), 0.0))
    return DynamicBudget(tuple(i.name for i in inputs), f, np.array(psd), np.array(variance))


def fusion_sources(
    budget: DynamicBudget,
    accelerometer_inputs: Sequence[str] = ACCELEROMETER_INPUTS,
    exclude: Sequence[str] = ("nut_offset",),
) -> tuple[FusedLengthNoise, AccelerometerGrade]:
    """Static strut-length sources from a dynamic budget: the accelerometer's inputs vs the others.

    ``exclude`` drops inputs that a static source already carries: by default
    the nut-offset process, whose physical causes (lead error, backlash) are
    the ``lead_error``, ``periodic_lead_error`` and ``backlash`` sources.
    """
    accel = [n for n in budget.names if n in accelerometer_inputs and n not in exclude]
    other = [n for n in budget.names if n not in accelerometer_inputs and n not in exclude]
    return (FusedLengthNoise(std_m=budget.std_of(other) if other else 0.0),
            AccelerometerGrade(std_m=budget.std_of(accel) if accel else 0.0))
