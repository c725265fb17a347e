"""The estimator's edge: accelerometer readings to m/s², temperature compensation, saturation."""

from __future__ import annotations

import numpy as np

from estimation.correction.temperature import compensate_temperature
from estimation.sensors.accelerometer import volts_to_acceleration
from estimation.sensors.units import g_to_m_s2
from hexapod.pipeline.settings import EstimatorSettings


def saturation_limits(settings: EstimatorSettings) -> np.ndarray:
    """``(6,)`` reading magnitude [m/s²] at or above which each accelerometer is saturated.

    Within 1.5 LSB of the range: the top ADC code, and the half-count of
    rounding a converted reading may add.
    """
    return np.array([s.range_m_s2 - 1.5 * s.lsb_m_s2 for s in settings.accelerometers])


def accelerations_si(settings: EstimatorSettings, accel_range: np.ndarray, accels: np.ndarray,
                     temperatures: np.ndarray | None = None, *, same: bool | None = None
                     ) -> tuple[np.ndarray, np.ndarray]:
    """Readings ``(..., 6)`` in ``settings.accel_units`` to m/s², and where they saturate.

    The readings are converted with each strut's accelerometer spec
    (sensitivity and zero-g for V), then compensated for temperature
    ``(..., 6)`` [°C] when given. Saturation is judged on the converted
    reading itself, before the compensation moves it: ``|a| >= accel_range``
    ``(6,)`` [m/s²]. ``same``: whether the six specs are equal (computed if None;
    a streaming caller passes it, as comparing six specs costs more than converting).
    """
    units, specs = settings.accel_units, settings.accelerometers
    if units == "m/s2" and temperatures is None:
        a = np.asarray(accels, dtype=float)
        return a, np.abs(a) >= accel_range
    if same is None:
        same = all(s == specs[0] for s in specs)
    accels = np.asarray(accels, dtype=float)
    if units == "V":
        a = volts_to_acceleration(accels, specs[0]) if same else np.stack(
            [volts_to_acceleration(accels[..., i], specs[i]) for i in range(6)], axis=-1)
    elif units == "g":
        a = g_to_m_s2(accels)
    else:
        a = accels
    saturated = np.abs(a) >= accel_range
    if temperatures is not None:
        a = compensate_temperature(a, temperatures, specs[0]) if same else np.stack(
            [compensate_temperature(a[..., i], temperatures[..., i], specs[i]) for i in range(6)],
            axis=-1)
    return np.asarray(a, dtype=float), saturated


__all__ = ["accelerations_si", "saturation_limits"]
