"""Twins of machines the project never saw (every strut's parameters drawn at random), and the oracle.

Accuracy claims are tested on these, not on the default twin the code was
developed on: structural modes and damping log-uniform over a wide range,
backlash, lead-error amplitude and phase, accelerometer bias, tilt and scale
error each drawn per strut. Deterministic for a seed.

:meth:`StrutRanges.widened` draws also what the default ranges hold at the
base spec's values: servo bandwidth and damping, the accelerometer's
bandwidth, filter order and environmental noise, a vibrating floor and the
DAQ's sample rate (moves: :mod:`hexapod.twin.randomised_motion`). The
default ranges draw exactly what they always drew, in the same order, so
figures measured on them do not move.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from estimation.filters.models import StrutModelSpec
from estimation.sensors.accelerometer import AccelerometerSpec
from estimation.sensors.encoder import EncoderSpec
from hexapod.pipeline.settings import EstimatorSettings
from hexapod.twin.hexapod_twin import HexapodTwinSpec
from hexapod.twin.strut_bed import StrutBedSpec
from hexapod.twin.toolpath import MotionLimits


@dataclass(frozen=True)
class StrutRanges:
    """Ranges the strut parameters are drawn from (SI units; log-uniform where marked).

    Attributes
    ----------
    mode_frequency_hz, mode_damping
        Structural mode [Hz] and damping ratio [-], log-uniform.
    backlash_m
        Screw backlash [m], uniform.
    lead_error_amplitude_m
        Periodic lead error amplitude [m], uniform (phase uniform on 2π).
    bias_g, tilt_deg, scale_factor_error
        Accelerometer bias [g], tilt [°] and scale error [-], uniform in ± the value.

    The ranges below are None by default: the value is the base spec's, and
    nothing is drawn for it.

    servo_bandwidth_hz
        Position-loop bandwidth of the servo [Hz], log-uniform.
    servo_damping
        Its damping ratio [-], uniform.
    accel_bandwidth_hz
        The accelerometer chain's −3 dB bandwidth [Hz], log-uniform, then
        held below 0.45 × the sample rate (a DAQ's anti-alias filter).
    accel_bandwidth_orders
        Orders of that response [-], one drawn with equal chances.
    vibration_noise_g, vibration_corner_hz
        The accelerometer's coloured environmental noise: rms [g] and corner
        [Hz], both log-uniform.
    floor_velocity_m_s, floor_vibration_hz
        A vibrating floor: rms velocity [m/s] (the unit of floor-vibration
        criteria) and centre frequency [Hz], both log-uniform; the rms
        acceleration is ``2π f v``. On the single bed along the strut, on the
        six-strut twin per base axis.
    sample_rate_hz
        DAQ rate [Hz], log-uniform, rounded to a whole Hz; the physics runs at
        about 10 kHz whatever it is (``oversample`` 2 to 20).
    """

    mode_frequency_hz: tuple[float, float] = (20.0, 150.0)
    mode_damping: tuple[float, float] = (0.01, 0.08)
    backlash_m: tuple[float, float] = (2e-6, 20e-6)
    lead_error_amplitude_m: tuple[float, float] = (1e-6, 6e-6)
    bias_g: float = 3e-3
    tilt_deg: float = 0.1
    scale_factor_error: float = 0.01
    servo_bandwidth_hz: tuple[float, float] | None = None
    servo_damping: tuple[float, float] | None = None
    accel_bandwidth_hz: tuple[float, float] | None = None
    accel_bandwidth_orders: tuple[int, ...] | None = None
    vibration_noise_g: tuple[float, float] | None = None
    vibration_corner_hz: tuple[float, float] | None = None
    floor_velocity_m_s: tuple[float, float] | None = None
    floor_vibration_hz: tuple[float, float] | None = None
    sample_rate_hz: tuple[float, float] | None = None

    @classmethod
    def widened(cls) -> StrutRanges:
        """Ranges far wider than the twin the estimator was developed on.

        Modes 12–200 Hz and damping 0.5–10 % (log-uniform); servo loops of
        10–80 Hz, damping 0.5–1.2; accelerometer chains of 150 Hz–1.5 kHz,
        order 1, 2 or 4, with 0.3–3 mg of environmental noise (corner
        5–50 Hz); a floor shaking at 10–200 µm/s rms (from a quiet
        laboratory to a workshop's floor) around 5–60 Hz; DAQ rates
        500 Hz–5 kHz. Backlash, lead error and the accelerometer's bias, tilt
        and scale error keep the default ranges.
        """
        return cls(mode_frequency_hz=(12.0, 200.0), mode_damping=(0.005, 0.10),
                   servo_bandwidth_hz=(10.0, 80.0), servo_damping=(0.5, 1.2),
                   accel_bandwidth_hz=(150.0, 1500.0), accel_bandwidth_orders=(1, 2, 4),
                   vibration_noise_g=(0.3e-3, 3e-3), vibration_corner_hz=(5.0, 50.0),
                   floor_velocity_m_s=(10e-6, 200e-6), floor_vibration_hz=(5.0, 60.0),
                   sample_rate_hz=(500.0, 5000.0))


def _log_uniform(rng: np.random.Generator, bounds: tuple[float, float]) -> float:
    return float(math.exp(rng.uniform(math.log(bounds[0]), math.log(bounds[1]))))


def _drawn(rng: np.random.Generator, bounds: tuple[float, float] | None, default: float, *,
           log: bool = True) -> float:
    if bounds is None:
        return default
    return _log_uniform(rng, bounds) if log else float(rng.uniform(*bounds))


def oversample_for(sample_rate_hz: float) -> int:
    """Physics steps per DAQ sample [-] that keep the physics near 10 kHz (2 to 20)."""
    return int(min(max(round(10_000.0 / sample_rate_hz), 2), 20))


def draw_sample_rate(rng: np.random.Generator, ranges: StrutRanges, default: float) -> float:
    """DAQ rate [Hz] from ``ranges.sample_rate_hz`` (whole Hz), or ``default`` when None."""
    if ranges.sample_rate_hz is None:
        return default
    return float(round(_log_uniform(rng, ranges.sample_rate_hz)))


def _widened_parts(rng: np.random.Generator, ranges: StrutRanges, base: StrutBedSpec,
                   sample_rate_hz: float) -> tuple[dict[str, object], dict[str, object]]:
    """The bed's and the accelerometer's fields that only the widened ranges draw."""
    accel = base.accelerometer
    bandwidth = min(_drawn(rng, ranges.accel_bandwidth_hz, accel.bandwidth_hz),
                    0.45 * sample_rate_hz) if ranges.accel_bandwidth_hz else accel.bandwidth_hz
    orders = ranges.accel_bandwidth_orders
    sensor = {"bandwidth_hz": bandwidth,
              "bandwidth_order": int(rng.choice(orders)) if orders else accel.bandwidth_order,
              "vibration_noise_g": _drawn(rng, ranges.vibration_noise_g, accel.vibration_noise_g),
              "vibration_corner_hz": _drawn(rng, ranges.vibration_corner_hz,
                                            accel.vibration_corner_hz)}
    floor_hz = _drawn(rng, ranges.floor_vibration_hz, base.floor_vibration_hz)
    floor_v = _drawn(rng, ranges.floor_velocity_m_s, 0.0)
    bed = {"servo_bandwidth_hz": _drawn(rng, ranges.servo_bandwidth_hz, base.servo_bandwidth_hz),
           "servo_damping": _drawn(rng, ranges.servo_damping, base.servo_damping, log=False),
           "floor_vibration_hz": floor_hz,
           "floor_vibration_m_s2": (2 * math.pi * floor_hz * floor_v if floor_v
                                    else base.floor_vibration_m_s2),
           "sample_rate_hz": sample_rate_hz,
           "oversample": (oversample_for(sample_rate_hz) if ranges.sample_rate_hz
                          else base.oversample)}
    return bed, sensor


def random_strut(rng: np.random.Generator, ranges: StrutRanges = StrutRanges(),
                 base: StrutBedSpec | None = None, *,
                 sample_rate_hz: float | None = None) -> StrutBedSpec:
    """One strut with parameters drawn from ``ranges`` (the rest from ``base``).

    ``sample_rate_hz`` [Hz]: the DAQ rate when the caller drew it (six
    struts share one); None draws it here from ``ranges.sample_rate_hz``
    (the base spec's rate when that is None).
    """
    base = StrutBedSpec() if base is None else base
    accel = AccelerometerSpec.kistler_8304b2(
        bias_m_s2=9.80665 * rng.uniform(-ranges.bias_g, ranges.bias_g),
        tilt_rad=math.radians(rng.uniform(-ranges.tilt_deg, ranges.tilt_deg)),
        scale_factor_error=rng.uniform(-ranges.scale_factor_error, ranges.scale_factor_error))
    encoder = EncoderSpec.paper_bed(
        lead_error_amplitude_m=rng.uniform(*ranges.lead_error_amplitude_m),
        lead_error_phase_rad=rng.uniform(0.0, 2 * math.pi))
    drawn = StrutBedSpec(
        sample_rate_hz=base.sample_rate_hz, oversample=base.oversample,
        servo_bandwidth_hz=base.servo_bandwidth_hz, servo_damping=base.servo_damping,
        backlash_m=rng.uniform(*ranges.backlash_m),
        mode_frequency_hz=_log_uniform(rng, ranges.mode_frequency_hz),
        mode_damping=_log_uniform(rng, ranges.mode_damping),
        thermal_growth_m_per_k=base.thermal_growth_m_per_k,
        temperature_start_c=base.temperature_start_c,
        temperature_rate_k_per_s=base.temperature_rate_k_per_s,
        encoder=encoder, accelerometer=accel, move=base.move)
    if ranges == StrutRanges(**{f: getattr(ranges, f) for f in _DEFAULT_DRAWN}):
        return drawn  # nothing more drawn: the default ranges' stream, as it always was
    # Drawn after the default ranges' draws, so those stay where they were in the stream.
    rate = (draw_sample_rate(rng, ranges, base.sample_rate_hz) if sample_rate_hz is None
            else float(sample_rate_hz))
    bed, sensor = _widened_parts(rng, ranges, base, rate)
    return replace(drawn, accelerometer=replace(accel, **sensor), **bed)


#: The fields every range set draws (the rest only when given).
_DEFAULT_DRAWN = ("mode_frequency_hz", "mode_damping", "backlash_m", "lead_error_amplitude_m",
                  "bias_g", "tilt_deg", "scale_factor_error")


def random_twin(seed: int, ranges: StrutRanges = StrutRanges(),
                limits: MotionLimits | None = None) -> HexapodTwinSpec:
    """A six-strut twin whose struts are drawn from ``ranges`` (seeded).

    With the widened ranges the six share one drawn DAQ rate and one
    accelerometer response (bandwidth and order: sensors of one type), and
    stand on one drawn floor (``floor_velocity_m_s`` per base axis), all from
    a stream of their own; bias, tilt, scale error and environmental noise
    stay each sensor's.
    """
    rng = np.random.default_rng([seed, 0x7A1D])
    machine = np.random.default_rng([seed, 0x7A1D, 1])
    rate = draw_sample_rate(machine, ranges, StrutBedSpec().sample_rate_hz)
    struts = tuple(random_strut(rng, ranges, sample_rate_hz=rate) for _ in range(6))
    if ranges.accel_bandwidth_hz is not None or ranges.accel_bandwidth_orders is not None:
        # Six sensors of one type on one DAQ: one response (the estimator's strut
        # filters are one bank, their states of one size).
        sensor = _widened_parts(machine, ranges, StrutBedSpec(), rate)[1]
        chain = {k: sensor[k] for k in ("bandwidth_hz", "bandwidth_order")}
        struts = tuple(replace(s, accelerometer=replace(s.accelerometer, **chain)) for s in struts)
    floor: dict[str, float] = {}
    if ranges.floor_velocity_m_s is not None:
        hz = _drawn(machine, ranges.floor_vibration_hz, HexapodTwinSpec.floor_vibration_hz)
        floor = {"floor_vibration_hz": hz, "floor_vibration_m_s2":
                 2 * math.pi * hz * _log_uniform(machine, ranges.floor_velocity_m_s)}
    return HexapodTwinSpec(struts=struts, limits=MotionLimits() if limits is None else limits,
                           **floor)


__all__ = ["StrutRanges", "draw_sample_rate", "oversample_for", "random_strut", "random_twin",
           "told_settings"]


def told_settings(spec: HexapodTwinSpec | None = None, base: EstimatorSettings | None = None
                  ) -> EstimatorSettings:
    """Estimator settings told the twin's true strut modes: an oracle for tests and benchmarks.

    A real machine's modes are identified from its data
    (:func:`hexapod.pipeline.identify_machine`); on a twin the truth is known,
    and the estimator given it is the bound identification is measured
    against. The other fields of the strut model are nominal (accelerometer
    white noise, a C5 screw's nut offset), the sensor response is the
    accelerometer's data sheet (``bandwidth_hz``, ``bandwidth_order``).
    """
    spec = HexapodTwinSpec() if spec is None else spec
    base = EstimatorSettings() if base is None else base
    filters = tuple(
        replace(StrutModelSpec(), mode_frequency_hz=s.mode_frequency_hz,
                mode_damping=s.mode_damping, nut_std_m=6e-6, nut_frequency_hz=3.0,
                nut_damping=1.0, accel_bandwidth_hz=s.accelerometer.bandwidth_hz,
                accel_bandwidth_order=min(s.accelerometer.bandwidth_order, 4))
        for s in spec.struts)
    return base.with_filters(filters, "told the twin's true modes")
