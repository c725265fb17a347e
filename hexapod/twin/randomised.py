"""Twins of machines the project never saw (every strut's parameters drawn at random), and the oracle.

Accuracy claims are tested on these, not on the default twin the code was
developed on: structural modes and damping log-uniform over a wide range,
backlash, lead-error amplitude and phase, accelerometer bias, tilt and scale
error each drawn per strut. Deterministic for a seed.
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
    """

    mode_frequency_hz: tuple[float, float] = (20.0, 150.0)
    mode_damping: tuple[float, float] = (0.01, 0.08)
    backlash_m: tuple[float, float] = (2e-6, 20e-6)
    lead_error_amplitude_m: tuple[float, float] = (1e-6, 6e-6)
    bias_g: float = 3e-3
    tilt_deg: float = 0.1
    scale_factor_error: float = 0.01


def _log_uniform(rng: np.random.Generator, bounds: tuple[float, float]) -> float:
    return float(math.exp(rng.uniform(math.log(bounds[0]), math.log(bounds[1]))))


def random_strut(rng: np.random.Generator, ranges: StrutRanges = StrutRanges(),
                 base: StrutBedSpec | None = None) -> StrutBedSpec:
    """One strut with parameters drawn from ``ranges`` (the rest from ``base``)."""
    base = StrutBedSpec() if base is None else base
    accel = AccelerometerSpec.kistler_8304b2(
        bias_m_s2=9.80665 * rng.uniform(-ranges.bias_g, ranges.bias_g),
        tilt_rad=math.radians(rng.uniform(-ranges.tilt_deg, ranges.tilt_deg)),
        scale_factor_error=rng.uniform(-ranges.scale_factor_error, ranges.scale_factor_error))
    encoder = EncoderSpec.paper_bed(
        lead_error_amplitude_m=rng.uniform(*ranges.lead_error_amplitude_m),
        lead_error_phase_rad=rng.uniform(0.0, 2 * math.pi))
    return StrutBedSpec(
        sample_rate_hz=base.sample_rate_hz, oversample=base.oversample,
        servo_bandwidth_hz=base.servo_bandwidth_hz, servo_damping=base.servo_damping,
        backlash_m=rng.uniform(*ranges.backlash_m),
        mode_frequency_hz=_log_uniform(rng, ranges.mode_frequency_hz),
        mode_damping=_log_uniform(rng, ranges.mode_damping),
        thermal_growth_m_per_k=base.thermal_growth_m_per_k,
        temperature_start_c=base.temperature_start_c,
        temperature_rate_k_per_s=base.temperature_rate_k_per_s,
        encoder=encoder, accelerometer=accel, move=base.move)


def random_twin(seed: int, ranges: StrutRanges = StrutRanges(),
                limits: MotionLimits | None = None) -> HexapodTwinSpec:
    """A six-strut twin whose struts are drawn from ``ranges`` (seeded)."""
    rng = np.random.default_rng([seed, 0x7A1D])
    struts = tuple(random_strut(rng, ranges) for _ in range(6))
    return HexapodTwinSpec(struts=struts, limits=MotionLimits() if limits is None else limits)


__all__ = ["StrutRanges", "random_strut", "random_twin", "told_settings"]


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
