"""Units at the edge: the factors of length and time, and the unit checks of a recording.

A recording in the wrong unit does not fail loudly by itself: encoders in mm
put every strut far outside its stroke (every pose NaN), accelerations in g
make the accelerometer a tenth of what it is. The checks here raise a one-line
:class:`~hexapod.errors.DataError` naming the column, the likely unit and the
option that converts it. The rules (the time unit's is
:func:`hexapod.edge_rules.time_base.check_time_unit`):

- **Lengths** (``enc1..enc6``, metres of strut length): the median of each
  column must lie within the machine's stroke widened by one stroke length on
  each side (strut faults and a few out-of-stroke samples are the
  estimator's to flag, not the file's). If not, and the value in another of
  :data:`RECORDING_LENGTH_UNITS` would lie in it, it names that unit.
- **Accelerometer** (``acc1..acc6`` in the declared unit): at rest an
  axial accelerometer reads gravity along its strut (``gravity_along_struts``,
  m/s², from the machine's geometry). The median of each column over the rest
  rows (the first ``warmup_s``, :func:`rest_rows`) is judged by
  :func:`estimation.sensors.units.rest_level_unit` (the rule one strut's chain
  uses too): within :data:`ACCEL_TOLERANCE` of it (or :data:`ACCEL_FLOOR`) in
  the declared unit it passes; matching in another unit (g, or V through the
  sensor's sensitivity, if every sample lies within the sensor's output swing)
  or with the opposite sign (a flipped axis) it is an error, where the two
  can be told apart; a level that matches nothing is left to the estimator's
  fault detection. One function, called by the command line and by
  :meth:`hexapod.pipeline.PoseEstimator.run` alike.

The conversions of one reading (g, V and m/s²; standard gravity) are
:mod:`estimation.sensors.units`'; :func:`accelerations_si` applies them to a
recording's or a sample's six columns with each strut's spec, then the
temperature compensation, and judges saturation (:func:`saturation_limits`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Protocol

import numpy as np

from estimation.correction.temperature import compensate_temperature
from estimation.errors import ConfigError, DataError
from estimation.sensors.accelerometer import AccelerometerSpec, inside_swing, volts_to_acceleration
from estimation.sensors.units import (
    REST_FLOOR_M_S2,
    REST_TOLERANCE,
    STANDARD_GRAVITY,
    g_to_m_s2,
    rest_level_unit,
)
from hexapod.edge_rules.time_base import check_time_unit


class HexapodGeometry(Protocol):
    """What the unit checks read of a machine's geometry (:class:`hexapod.geometry.HexapodGeometry`)."""

    base_anchors: np.ndarray
    platform_anchors: np.ndarray
    home_pose: np.ndarray


class EstimatorSettings(Protocol):
    """What the conversion reads of the estimator's settings (:class:`hexapod.pipeline.EstimatorSettings`)."""

    accel_units: str
    accelerometers: tuple[AccelerometerSpec, ...]

#: Metres per length unit (``[actuators] units``, geometry and pose tables).
LENGTH_UNITS: dict[str, float] = {"m": 1.0, "mm": 1e-3, "um": 1e-6, "inch": 0.0254}
#: The units a recording's encoder columns may be in (``--length-units``): a strut
#: DAQ writes metric lengths, so an inch is never guessed for a column.
RECORDING_LENGTH_UNITS: tuple[str, ...] = ("m", "mm", "um")
#: Accelerometer units a recording may be written in (``accel_units``).
ACCEL_UNITS: tuple[str, ...] = ("m/s2", "g", "V")
#: The rest-level band of the accelerometer check: a fraction of |g along the strut|,
#: at least ACCEL_FLOOR [m/s²] (the numbers of :func:`rest_level_unit`, named here).
ACCEL_TOLERANCE = REST_TOLERANCE
ACCEL_FLOOR = REST_FLOOR_M_S2
#: A reading within this many LSB of the accelerometer's range is saturated.
SATURATION_LSB = 1.5


def length_factor(units: str) -> float:
    """Metres per ``units`` (one of :data:`LENGTH_UNITS`); ``ConfigError`` otherwise."""
    try:
        return LENGTH_UNITS[units]
    except (KeyError, TypeError):
        raise ConfigError(f"units: {units!r}; expected one of {sorted(LENGTH_UNITS)}") from None


def _names(prefix: str, k: int, columns: Sequence[str] | None) -> tuple[str, ...]:
    return tuple(columns) if columns is not None else tuple(f"{prefix}{j + 1}" for j in range(k))


def check_lengths(
    lengths: np.ndarray,
    stroke: tuple[float, float],
    *,
    columns: Sequence[str] | None = None,
    source: str = "<memory>",
) -> None:
    """Raise if a column of strut lengths ``(N, k)`` cannot be metres for ``stroke`` [m].

    Raises
    ------
    DataError
        Naming the first bad column (``enc1..`` unless ``columns``), its
        median, the stroke, the likely unit and ``--length-units``.
    """
    lo, hi = (float(v) for v in stroke)
    if not 0 < lo < hi:
        raise DataError(f"stroke: {stroke!r}; expected (length_min, length_max) with 0 < min < max [m]")
    span = hi - lo
    band = (lo - span, hi + span)
    lengths = np.asarray(lengths, dtype=float).reshape(len(lengths), -1)
    for j, name in enumerate(_names("enc", lengths.shape[1], columns)):
        finite = lengths[:, j][np.isfinite(lengths[:, j])]
        if finite.size == 0:
            continue
        median = float(np.median(finite))
        if band[0] <= median <= band[1]:
            continue
        for unit in RECORDING_LENGTH_UNITS:
            scale = LENGTH_UNITS[unit]
            if unit != "m" and band[0] <= median * scale <= band[1]:
                raise DataError(
                    f"{source}: column {name!r}: median {median:.6g} m is outside the stroke "
                    f"[{lo:.4g}, {hi:.4g}] m; it looks like {unit} ({median * scale:.4g} m): "
                    f"use --length-units {unit}"
                )
        raise DataError(
            f"{source}: column {name!r}: median {median:.6g} m; expected a strut length in metres "
            f"near the stroke [{lo:.4g}, {hi:.4g}] m"
        )


def rest_rows(t: np.ndarray, warmup_s: float) -> int:
    """How many first rows of times ``t`` [s] are the rest the accelerometer check reads:
    those within ``warmup_s`` of the start (at least one)."""
    t = np.asarray(t, dtype=float)
    return max(int(np.searchsorted(t, t[0] + warmup_s, side="left")), 1)


def volts_converter(accelerometers: Sequence[AccelerometerSpec]
                    ) -> Callable[[np.ndarray], np.ndarray]:
    """Converter of ``(k,)`` volts, one per column, to m/s² with each column's spec."""
    specs = tuple(accelerometers)

    def convert(levels: np.ndarray) -> np.ndarray:
        return np.array([float(volts_to_acceleration(v, s))
                         for v, s in zip(levels, specs, strict=True)])
    return convert


def check_accel_levels(
    accels: np.ndarray,
    gravity_along_struts: np.ndarray,
    *,
    accel_units: str = "m/s2",
    volts_to_m_s2: Callable[[np.ndarray], np.ndarray] | None = None,
    not_volts: Sequence[bool] | None = None,
    columns: Sequence[str] | None = None,
    source: str = "<memory>",
) -> None:
    """Raise if an accelerometer column's rest level is in another unit or flipped.

    Each column's median is judged by :func:`estimation.sensors.units.rest_level_unit`.

    Parameters
    ----------
    accels
        ``(N, k)`` raw accelerometer columns in ``accel_units``, the rest
        rows (:func:`rest_rows`).
    gravity_along_struts
        ``(k,)`` what each sensor reads at rest [m/s²]: the specific force
        ``-u_i · g`` along strut ``i``'s axis.
    accel_units
        The declared unit, one of :data:`ACCEL_UNITS`.
    volts_to_m_s2
        Converter of a ``(k,)`` array of volts (one per column) to m/s², for
        the ``V`` hypothesis (:func:`volts_converter`); ``None`` skips that hypothesis.
    not_volts
        ``(k,)`` True where a column cannot be volts (it leaves the sensor's
        output swing somewhere); default: no column ruled out.

    Raises
    ------
    DataError
        Naming the first bad column, its rest level, the expected one, the
        likely unit (or the flipped axis) and ``--accel-units``.
    """
    accels = np.asarray(accels, dtype=float).reshape(len(accels), -1)
    k = accels.shape[1]
    expected = np.asarray(gravity_along_struts, dtype=float).reshape(-1)
    if expected.shape[0] != k:
        raise DataError(f"gravity_along_struts: shape {expected.shape}; expected "
                        f"({k},), one per accelerometer column")
    levels = np.array([np.median(c[np.isfinite(c)]) if np.isfinite(c).any() else np.nan
                       for c in accels.T])
    known = ("m/s2", "g") if volts_to_m_s2 is None else ("m/s2", "g", "V")
    if accel_units not in known:
        raise DataError(f"accel_units: {accel_units!r}; expected one of {known}")
    for j, name in enumerate(_names("acc", k, columns)):
        if not np.isfinite(levels[j]):
            continue
        to_m_s2: dict[str, Callable[[float], float]] = {
            "m/s2": float, "g": lambda x: x * STANDARD_GRAVITY}
        if volts_to_m_s2 is not None:
            to_m_s2["V"] = lambda x, j=j: float(np.asarray(volts_to_m_s2(np.full(k, x)))[j])
        ruled_out = ("V",) if not_volts is not None and not_volts[j] else ()
        verdict = rest_level_unit(float(levels[j]), float(expected[j]), accel_units, to_m_s2,
                                  ruled_out=ruled_out)
        if verdict is None:
            continue
        where = (f"{source}: column {name!r}: rest level {levels[j]:.4g} {accel_units}; gravity "
                 f"along the strut gives {expected[j]:.4g} m/s2")
        if verdict == "flipped":
            raise DataError(f"{where}: opposite sign, a flipped sensor axis; mount it the other "
                            f"way or negate the column (expected the sign of gravity along the strut)")
        raise DataError(f"{where}: it looks like {verdict}: use --accel-units {verdict} "
                        f"(accel_units = {verdict!r} in the model file's [estimator])")


def gravity_along_struts(geometry: HexapodGeometry) -> np.ndarray:
    """``(6,)`` rest reading of each axial accelerometer at the home pose [m/s²]: ``-u_i·g``."""
    from kinematics import GRAVITY_BASE, strut_directions

    u = strut_directions(geometry.base_anchors, geometry.platform_anchors, geometry.home_pose)
    return -np.einsum("ij,j->i", u, np.asarray(GRAVITY_BASE, dtype=float))


def check_accel_units(
    t: np.ndarray,
    accels: np.ndarray,
    geometry: HexapodGeometry,
    *,
    accel_units: str,
    accelerometers: Sequence[AccelerometerSpec],
    warmup_s: float,
    source: str = "<memory>",
) -> None:
    """The accelerometer unit check of a six-strut recording for a machine and its sensors.

    :func:`check_accel_levels` on the rest rows (the first ``warmup_s`` [s] of
    ``t`` ``(N,)``) of ``accels`` ``(N, 6)`` in ``accel_units``, against gravity
    along each strut at the home pose of ``geometry``, the ``V`` hypothesis
    through each strut's ``accelerometers`` spec. The command line and
    :meth:`hexapod.pipeline.PoseEstimator.run` both call this.
    """
    accels = np.asarray(accels, dtype=float)
    specs = tuple(accelerometers)
    check_accel_levels(accels[:rest_rows(t, warmup_s)], gravity_along_struts(geometry),
                       accel_units=accel_units, volts_to_m_s2=volts_converter(specs),
                       not_volts=[not inside_swing(accels[:, j], s) for j, s in enumerate(specs)],
                       source=source)


def saturation_limits(settings: EstimatorSettings) -> np.ndarray:
    """``(6,)`` reading magnitude [m/s²] at or above which each accelerometer is saturated.

    Within :data:`SATURATION_LSB` (1.5) LSB of the range: the top ADC code, and
    the half-count of rounding a converted reading may add.
    """
    return np.array([s.range_m_s2 - SATURATION_LSB * s.lsb_m_s2 for s in settings.accelerometers])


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


def check_units(
    t: np.ndarray,
    encoders: np.ndarray,
    accels: np.ndarray,
    *,
    stroke: tuple[float, float],
    gravity_along_struts: np.ndarray | None = None,
    accel_units: str = "m/s2",
    volts_to_m_s2: Callable[[np.ndarray], np.ndarray] | None = None,
    warmup_s: float | None = None,
    source: str = "<memory>",
) -> None:
    """Run the three unit checks on a six-strut recording's columns (see the module rules).

    Parameters
    ----------
    t, encoders, accels
        ``(N,)`` [s], ``(N, 6)`` [m] and ``(N, 6)`` [``accel_units``].
    stroke
        ``(length_min, length_max)`` of the machine's struts [m].
    gravity_along_struts
        ``(6,)`` rest reading of each accelerometer [m/s²]; ``None`` skips
        the accelerometer check.
    accel_units, volts_to_m_s2
        As in :func:`check_accel_levels`.
    warmup_s
        The rest at the start [s] whose rows the accelerometer check reads
        (:func:`rest_rows`); ``None``: every row.
    source
        File name for the messages.

    Raises
    ------
    DataError
        One line naming the column, the likely unit and the option that fixes it.
    """
    check_time_unit(t, source=source)
    check_lengths(encoders, stroke, source=source)
    if gravity_along_struts is not None:
        rest = len(accels) if warmup_s is None else rest_rows(t, warmup_s)
        check_accel_levels(np.asarray(accels)[:rest], gravity_along_struts,
                           accel_units=accel_units, volts_to_m_s2=volts_to_m_s2, source=source)


__all__ = [
    "ACCEL_FLOOR",
    "ACCEL_TOLERANCE",
    "ACCEL_UNITS",
    "LENGTH_UNITS",
    "RECORDING_LENGTH_UNITS",
    "SATURATION_LSB",
    "accelerations_si",
    "check_accel_levels",
    "check_accel_units",
    "check_lengths",
    "check_units",
    "gravity_along_struts",
    "length_factor",
    "rest_rows",
    "saturation_limits",
    "volts_converter",
]
