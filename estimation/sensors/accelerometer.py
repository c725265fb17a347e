"""Error model of a single-axis accelerometer at the strut end (paper §2.2).

The sensed acceleration along the strut axis is

    sensed = (1 + sf(T)) · (cos β · axial + sin β · transverse) + b(T) + n_white + n_vib

with ``sf(T) = scale_factor_error + K_ST·(T − T_ref)`` and
``b(T) = bias + K_oT·(T − T_ref)``. The sum is band-limited by the sensor's
response, saturated at ±``range_g`` and read by an ADC, as on the paper's bed.
A constant bias ``b`` integrates to a position error ``½·b·t²`` (paper Eq. 1);
a tilt ``β`` of a horizontal strut leaks gravity in as ``g·sin β``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import signal

from estimation.errors import ConfigError, DataError
from estimation.sensors.units import STANDARD_GRAVITY, g_to_volts, rest_level_unit, volts_to_g
from estimation.sensors.validation import (
    as_finite,
    as_time,
    check_last_axis,
    sample_period,
    spec_from_defaults,
)

__all__ = [
    "AccelerometerSpec",
    "acceleration_to_volts",
    "check_accelerometer_units",
    "detect_saturation",
    "inside_swing",
    "simulate_accelerometer",
    "volts_to_acceleration",
]

Output = Literal["m/s2", "V"]


@dataclass(frozen=True)
class AccelerometerSpec:
    """Immutable description of an accelerometer and its acquisition chain.

    Fields whose unit is not SI carry it in their name (the data-sheet units).

    Parameters
    ----------
    range_g : measuring range ±g; the output saturates beyond it.
    sensitivity_v_per_g : nominal sensitivity, V/g.
    zero_g_v : output voltage at zero acceleration, V.
    resolution_g : data-sheet resolution (smallest detectable change), g.
    bandwidth_hz : upper −3 dB frequency of the sensor response, Hz.
    noise_density_g_per_sqrt_hz : white electrical noise, one-sided density, g/√Hz.
    vibration_noise_g : rms of the coloured environmental noise, g.
    vibration_corner_hz : corner frequency of that first-order Gauss–Markov noise, Hz.
    bias_m_s2 : zero-g bias at the reference temperature, m/s².
    bias_temp_coeff_m_s2_per_k : bias drift K_oT, m/s² per K.
    scale_factor_error : relative sensitivity error at the reference temperature.
    scale_temp_coeff_per_k : relative sensitivity drift K_ST, 1/K.
    tilt_rad : misalignment β between sensing axis and strut axis, rad.
    adc_bits : ADC word length.
    adc_range_v : ADC input range (low, high), V.
    reference_temperature_c : temperature at which bias and scale error hold, °C.
    bandwidth_order : order of the Butterworth response standing in for the sensor's.
    """

    range_g: float
    sensitivity_v_per_g: float
    zero_g_v: float
    resolution_g: float
    bandwidth_hz: float
    noise_density_g_per_sqrt_hz: float
    vibration_noise_g: float
    vibration_corner_hz: float
    bias_m_s2: float
    bias_temp_coeff_m_s2_per_k: float
    scale_factor_error: float
    scale_temp_coeff_per_k: float
    tilt_rad: float
    adc_bits: int
    adc_range_v: tuple[float, float]
    reference_temperature_c: float = 22.0
    bandwidth_order: int = 2

    def __post_init__(self) -> None:
        for f in fields(self):
            if f.name in ("adc_bits", "adc_range_v", "bandwidth_order"):
                continue
            value = getattr(self, f.name)
            if not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ConfigError(f"AccelerometerSpec.{f.name}: {value!r}; expected a finite number")
        _positive("range_g", self.range_g)
        _positive("sensitivity_v_per_g", self.sensitivity_v_per_g)
        _positive("bandwidth_hz", self.bandwidth_hz)
        _positive("vibration_corner_hz", self.vibration_corner_hz)
        for name in ("resolution_g", "noise_density_g_per_sqrt_hz", "vibration_noise_g"):
            if getattr(self, name) < 0:
                raise ConfigError(f"AccelerometerSpec.{name}: {getattr(self, name)!r}; expected >= 0")
        if self.scale_factor_error <= -1.0:
            raise ConfigError(
                f"AccelerometerSpec.scale_factor_error: {self.scale_factor_error!r}; expected > -1"
            )
        if abs(self.tilt_rad) >= math.pi / 2:
            raise ConfigError(
                f"AccelerometerSpec.tilt_rad: {self.tilt_rad!r}; expected |tilt| < pi/2 rad"
            )
        if not isinstance(self.adc_bits, int) or not 1 <= self.adc_bits <= 32:
            raise ConfigError(f"AccelerometerSpec.adc_bits: {self.adc_bits!r}; expected 1..32")
        if not isinstance(self.bandwidth_order, int) or not 1 <= self.bandwidth_order <= 8:
            raise ConfigError(
                f"AccelerometerSpec.bandwidth_order: {self.bandwidth_order!r}; expected 1..8"
            )
        try:
            lo, hi = (float(v) for v in self.adc_range_v)
        except (TypeError, ValueError) as exc:
            raise ConfigError(
                f"AccelerometerSpec.adc_range_v: {self.adc_range_v!r}; expected (low, high) in V"
            ) from exc
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            raise ConfigError(
                f"AccelerometerSpec.adc_range_v: {self.adc_range_v!r}; expected finite low < high"
            )
        if not lo <= self.zero_g_v <= hi:
            raise ConfigError(
                f"AccelerometerSpec.zero_g_v: {self.zero_g_v!r} V; expected inside "
                f"adc_range_v [{lo}, {hi}] V"
            )
        object.__setattr__(self, "adc_range_v", (lo, hi))

    @classmethod
    def kistler_8304b2(cls, **overrides: Any) -> AccelerometerSpec:
        """Return the paper's Table 1 sensor (Kistler 8304B2 on a 16-bit DAQ).

        Data-sheet values: ±2 g, 1000 mV/g, 2.5 V zero-g, 140 µg resolution,
        0–300 Hz; the paper's drifts K_oT = 0.002 g/°C and K_ST = 0.02 %FS/°C,
        with %FS read as a relative sensitivity change (0.02 % per K = 2e-4/K),
        and its tilt example β = 0.05°. Assumed here, not in the paper: the
        white-noise density that spreads the 140 µg resolution over the
        300 Hz band (140 µg/√300 Hz), a 1 mg bias (Fig. 5's example), a 0.5 %
        residual scale error, 1 mg rms vibration noise with a 20 Hz corner,
        and a 0–5 V ADC range (LSB 76 µV ≈ 78 µg, finer than the resolution).
        Keyword ``overrides`` replace any field.
        """
        values: dict[str, Any] = {
            "range_g": 2.0,
            "sensitivity_v_per_g": 1.0,
            "zero_g_v": 2.5,
            "resolution_g": 140e-6,
            "bandwidth_hz": 300.0,
            "noise_density_g_per_sqrt_hz": 140e-6 / math.sqrt(300.0),
            "vibration_noise_g": 1e-3,
            "vibration_corner_hz": 20.0,
            "bias_m_s2": 1e-3 * STANDARD_GRAVITY,
            "bias_temp_coeff_m_s2_per_k": 0.002 * STANDARD_GRAVITY,
            "scale_factor_error": 0.005,
            "scale_temp_coeff_per_k": 0.02e-2,
            "tilt_rad": math.radians(0.05),
            "adc_bits": 16,
            "adc_range_v": (0.0, 5.0),
            "reference_temperature_c": 22.0,
        }
        return spec_from_defaults(cls, values, overrides, "AccelerometerSpec.kistler_8304b2")

    @property
    def lsb_v(self) -> float:
        """ADC quantisation step, V."""
        lo, hi = self.adc_range_v
        return (hi - lo) / 2**self.adc_bits

    @property
    def lsb_m_s2(self) -> float:
        """ADC quantisation step referred to the input, m/s²."""
        return self.lsb_v / self.sensitivity_v_per_g * STANDARD_GRAVITY

    @property
    def range_m_s2(self) -> float:
        """Measuring range, m/s² (the output saturates at ± this value)."""
        return self.range_g * STANDARD_GRAVITY


def _positive(name: str, value: float) -> None:
    if value <= 0:
        raise ConfigError(f"AccelerometerSpec.{name}: {value!r}; expected > 0")


def volts_to_acceleration(volts: ArrayLike, spec: AccelerometerSpec) -> NDArray[np.float64]:
    """Convert sensor output voltage (any shape) to m/s² through the nominal sensitivity."""
    a_g = volts_to_g(volts, zero_g_v=spec.zero_g_v, sensitivity_v_per_g=spec.sensitivity_v_per_g)
    return a_g * STANDARD_GRAVITY


def acceleration_to_volts(a_m_s2: ArrayLike, spec: AccelerometerSpec) -> NDArray[np.float64]:
    """Convert m/s² (any shape) to the sensor output voltage through the nominal sensitivity."""
    a_g = np.asarray(a_m_s2, dtype=float) / STANDARD_GRAVITY
    return g_to_volts(a_g, zero_g_v=spec.zero_g_v, sensitivity_v_per_g=spec.sensitivity_v_per_g)


def _coloured_noise(
    shape: tuple[int, ...], period_s: float, rms: float, corner_hz: float, rng: np.random.Generator
) -> NDArray[np.float64]:
    # First-order Gauss–Markov (an AR(1) sequence), started in its stationary
    # distribution so the record has no warm-up transient.
    phi = math.exp(-2.0 * math.pi * corner_hz * period_s)
    drive = rng.standard_normal(shape) * rms * math.sqrt(1.0 - phi * phi)
    start = rng.standard_normal((*shape[:-1], 1)) * rms * phi
    out, _ = signal.lfilter([1.0], [1.0, -phi], drive, axis=-1, zi=start)
    return out


def _band_limit(x: NDArray[np.float64], fs_hz: float, spec: AccelerometerSpec) -> NDArray[np.float64]:
    if spec.bandwidth_hz >= 0.5 * fs_hz:
        return x  # the sampled record cannot hold anything above Nyquist anyway
    sos = signal.butter(spec.bandwidth_order, spec.bandwidth_hz, fs=fs_hz, output="sos")
    # Start the response in steady state at the first sample: a sensor that has
    # been powered for a while shows no switch-on transient.
    zi = signal.sosfilt_zi(sos)
    zi = zi.reshape(zi.shape[0], *([1] * (x.ndim - 1)), 2) * x[..., :1][None, ...]
    y, _ = signal.sosfilt(sos, x, axis=-1, zi=zi)
    return y


def simulate_accelerometer(
    spec: AccelerometerSpec,
    t: ArrayLike,
    axial_specific_force: ArrayLike,
    *,
    transverse_specific_force: ArrayLike | None = None,
    temperature_c: ArrayLike | None = None,
    rng: np.random.Generator,
    output: Output = "m/s2",
) -> NDArray[np.float64]:
    """Simulate the accelerometer's sampled output.

    Parameters
    ----------
    spec : the sensor.
    t : (N,) s, uniformly sampled sample times.
    axial_specific_force : (..., N) m/s², true specific force along the strut axis.
    transverse_specific_force : (..., N) or scalar m/s² across the axis in the tilt
        plane; default +g, what a horizontal strut at rest feels.
    temperature_c : (..., N) or scalar °C; default the reference temperature.
    rng : source of the white and coloured noise.
    output : ``"m/s2"`` (ADC codes converted back through the nominal
        sensitivity) or ``"V"`` (the quantised voltage).

    Returns
    -------
    (..., N) array in the requested unit.
    """
    if output not in ("m/s2", "V"):
        raise ConfigError(f"output: {output!r}; expected 'm/s2' or 'V'")
    t = as_time(t)
    n = t.size
    period = sample_period(t)
    axial = as_finite("axial_specific_force", axial_specific_force, unit="m/s^2")
    check_last_axis("axial_specific_force", axial, n)
    transverse = as_finite(
        "transverse_specific_force",
        STANDARD_GRAVITY if transverse_specific_force is None else transverse_specific_force,
        unit="m/s^2",
    )
    temp = as_finite(
        "temperature_c",
        spec.reference_temperature_c if temperature_c is None else temperature_c,
        unit="degC",
    )
    try:
        transverse = np.broadcast_to(transverse, axial.shape)
        temp = np.broadcast_to(temp, axial.shape)
    except ValueError as exc:
        raise DataError(
            f"transverse_specific_force/temperature_c: shapes {np.shape(transverse)}, "
            f"{np.shape(temp)}; expected scalars or broadcastable to {axial.shape}"
        ) from exc

    d_temp = temp - spec.reference_temperature_c
    scale = 1.0 + spec.scale_factor_error + spec.scale_temp_coeff_per_k * d_temp
    bias = spec.bias_m_s2 + spec.bias_temp_coeff_m_s2_per_k * d_temp
    beta = spec.tilt_rad
    sensed = scale * (math.cos(beta) * axial + math.sin(beta) * transverse) + bias

    # White noise of one-sided density N0 sampled at fs has variance N0·fs/2;
    # the band limit below then shapes it to the sensor's own bandwidth.
    white_std = spec.noise_density_g_per_sqrt_hz * STANDARD_GRAVITY * math.sqrt(0.5 / period)
    if white_std > 0:
        sensed = sensed + white_std * rng.standard_normal(sensed.shape)
    if spec.vibration_noise_g > 0:
        sensed = sensed + _coloured_noise(
            sensed.shape,
            period,
            spec.vibration_noise_g * STANDARD_GRAVITY,
            spec.vibration_corner_hz,
            rng,
        )
    sensed = _band_limit(sensed, 1.0 / period, spec)
    sensed = np.clip(sensed, -spec.range_m_s2, spec.range_m_s2)

    lo = spec.adc_range_v[0]
    volts = acceleration_to_volts(sensed, spec)
    codes = np.clip(np.round((volts - lo) / spec.lsb_v), 0, 2**spec.adc_bits - 1)
    volts_q = lo + codes * spec.lsb_v
    if output == "V":
        return volts_q
    return volts_to_acceleration(volts_q, spec)


def detect_saturation(
    accel: ArrayLike, spec: AccelerometerSpec, *, units: Output = "m/s2"
) -> NDArray[np.bool_]:
    """Flag samples within one ADC LSB of the range limits or the ADC rails.

    ``accel`` (..., N) is in m/s² or, with ``units="V"``, in volts. Returns a
    boolean mask of the same shape; NaN input raises DataError.
    """
    if units not in ("m/s2", "V"):
        raise ConfigError(f"units: {units!r}; expected 'm/s2' or 'V'")
    values = as_finite("accel", accel, unit="m/s^2" if units == "m/s2" else "V")
    volts = values if units == "V" else acceleration_to_volts(values, spec)
    lsb = spec.lsb_v
    swing = spec.range_g * spec.sensitivity_v_per_g
    lo = max(spec.zero_g_v - swing, spec.adc_range_v[0])
    hi = min(spec.zero_g_v + swing, spec.adc_range_v[1] - lsb)  # top ADC code is hi_rail − LSB
    slack = lsb * (1.0 + 1e-6)  # float round-off of values converted from m/s²
    return (volts <= lo + slack) | (volts >= hi - slack)


def inside_swing(values: ArrayLike, spec: AccelerometerSpec) -> bool:
    """Whether every finite value lies within the sensor's output swing ``zero_g_v ± range_g·sensitivity``
    [V]: only then can a series be the sensor's voltage."""
    v = np.asarray(values, dtype=float)
    swing = spec.range_g * spec.sensitivity_v_per_g
    return bool(np.all(np.abs(v[np.isfinite(v)] - spec.zero_g_v) <= swing))


def check_accelerometer_units(
    accel_m_s2: ArrayLike,
    spec: AccelerometerSpec,
    *,
    stationary: ArrayLike | None = None,
    expected_rest_m_s2: float = 0.0,
) -> None:
    """Raise DataError if an "m/s²" series looks like the sensor's voltage, g, or a flipped axis.

    The rest level (the median of the ``stationary`` samples) is judged by
    :func:`estimation.sensors.units.rest_level_unit` against
    ``expected_rest_m_s2`` (the gravity component a correct m/s² reading shows
    at rest: 0 for a horizontal strut, ``g·sin(elevation)`` for an inclined one
    — pass it, or a strut inclined near 15° would look like volts). A voltage
    read as m/s² sits at ``zero_g_v`` (2.5 for the paper's sensor) at rest, and
    the whole record stays inside ``zero_g_v ± range_g·sensitivity``; a record
    that leaves that swing is not volts. A bipolar sensor (zero-g output near
    the expected rest reading) cannot be told from m/s² at rest and passes.

    Parameters
    ----------
    accel_m_s2 : (N,) samples claimed to be m/s².
    spec : the sensor, for ``zero_g_v`` and the sensitivity.
    stationary : (N,) boolean mask of rest samples; default all samples.
    expected_rest_m_s2 : what a correct reading averages to at rest, m/s².
    """
    values = as_finite("accel", accel_m_s2, unit="m/s^2")
    if values.ndim != 1 or values.size == 0:
        raise DataError(f"accel: shape {values.shape}; expected a non-empty 1-D array (N,)")
    rest = values
    if stationary is not None:
        mask = np.asarray(stationary, dtype=bool)
        if mask.shape != values.shape:
            raise DataError(f"stationary: shape {mask.shape}; expected {values.shape}")
        if not mask.any():
            raise DataError("stationary: no rest sample selected; expected at least one")
        rest = values[mask]
    level = float(np.median(rest))
    to_m_s2 = {"m/s^2": float, "V": lambda v: float(volts_to_acceleration(v, spec)),
               "g": lambda a: a * STANDARD_GRAVITY}
    verdict = rest_level_unit(level, expected_rest_m_s2, "m/s^2", to_m_s2,
                              ruled_out=() if inside_swing(values, spec) else ("V",))
    where = f"accel: rest level {level:.4g} 'm/s^2'"
    if verdict == "V":
        swing = spec.range_g * spec.sensitivity_v_per_g
        raise DataError(
            f"{where} is the sensor's zero-g output {spec.zero_g_v} V and every sample lies "
            f"within {spec.zero_g_v} ± {swing} V; expected about {expected_rest_m_s2} m/s^2 at "
            "rest: volts read as m/s^2? Set the accelerometer units to 'V' or convert with "
            "volts_to_acceleration"
        )
    if verdict == "g":
        raise DataError(f"{where}; expected about {expected_rest_m_s2} m/s^2 at rest: g read as "
                        "m/s^2? Multiply by STANDARD_GRAVITY (g_to_m_s2)")
    if verdict == "flipped":
        raise DataError(f"{where}; expected about {expected_rest_m_s2} m/s^2 at rest: the "
                        "opposite sign, a flipped sensor axis; negate the series")
