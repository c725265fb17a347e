"""Unit sanity at the edge: lengths, time and accelerometer columns in the units they claim.

A recording in the wrong unit does not fail loudly by itself: encoders in mm
put every strut far outside its stroke (every pose NaN), a time column in ms
makes every step a thousand times too long (the filter trusts the encoder a
thousand times too little). :func:`check_units` runs right after reading and
raises a one-line :class:`~hexapod.errors.DataError` naming the column, the
likely unit and the option that converts it. The rules:

- **Lengths** (``enc1..enc6``, metres of strut length): the median of each
  column must lie within the machine's stroke widened by one stroke length on
  each side (strut faults and a few out-of-stroke samples are the
  estimator's to flag, not the file's). If not, and ``value · 1e-3`` or
  ``value · 1e-6`` would lie in it, the unit is mm or µm.
- **Time** (``t``, seconds): the median step must correspond to a rate between
  :data:`MIN_RATE_HZ` (10 Hz) and :data:`MAX_RATE_HZ` (1 MHz). Sensor fusion on
  a PKM needs the accelerometer's band (hundreds of Hz) and servo rates are
  1-20 kHz; nothing slower than 10 Hz is a dynamic data stream, nothing faster
  than 1 MHz is a strut DAQ. So a "1 s" step is a 1 kHz stream in ms, a
  "1000 s" step one in µs.
- **Accelerometer** (``acc1..acc6`` in the declared unit): at rest an
  axial accelerometer reads gravity along its strut, which the caller gives
  (``gravity_along_struts``, m/s², from the machine's geometry). The median of
  each column (a recording is mostly rests and balanced moves) is compared
  with it: a level matching in another unit (g, or V through the
  sensor's sensitivity) or with the opposite sign (a flipped axis) is an
  error; a level that matches nothing is left to the estimator's fault
  detection.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from estimation.errors import DataError
from hexapod.io.recording import ACCEL_COLUMNS, ENCODER_COLUMNS

__all__ = [
    "LENGTH_SCALES",
    "MAX_RATE_HZ",
    "MIN_RATE_HZ",
    "TIME_SCALES",
    "check_accel_levels",
    "check_lengths",
    "check_time_unit",
    "check_units",
]

#: Slowest and fastest plausible sample rates of a PKM data stream [Hz].
MIN_RATE_HZ = 10.0
MAX_RATE_HZ = 1e6
#: Factor to metres of each length unit the CLI accepts (``--length-units``).
LENGTH_SCALES: dict[str, float] = {"m": 1.0, "mm": 1e-3, "um": 1e-6}
#: Factor to seconds of each time unit the CLI accepts (``--time-units``).
TIME_SCALES: dict[str, float] = {"s": 1.0, "ms": 1e-3, "us": 1e-6}
#: Standard gravity [m/s²] (for the "looks like g" test).
STANDARD_GRAVITY = 9.80665
#: Rest level agreement: within this fraction of |g along the strut|, or ACCEL_FLOOR.
ACCEL_TOLERANCE = 0.25
#: Absolute floor of the agreement band [m/s²] (struts near horizontal read ~0).
ACCEL_FLOOR = 1.0


def check_time_unit(t: np.ndarray, *, column: str = "t", source: str = "<memory>") -> None:
    """Raise if the median step of ``t`` cannot be seconds (see the module rules).

    Raises
    ------
    DataError
        Naming the column, the median step, the likely unit and ``--time-units``.
    """
    t = np.asarray(t, dtype=float)
    if t.size < 2:
        return
    step = float(np.median(np.diff(t)))
    if not step > 0:
        return
    low, high = 1.0 / MAX_RATE_HZ, 1.0 / MIN_RATE_HZ
    if low <= step <= high:
        return
    for unit, scale in TIME_SCALES.items():
        if unit != "s" and low <= step * scale <= high:
            raise DataError(
                f"{source}: column {column!r}: median step {step:.6g} s ({1 / step:.3g} Hz) is not "
                f"a plausible sample rate; the time looks like {unit} (a "
                f"{1 / (step * scale):.4g} Hz stream): use --time-units {unit}"
            )
    raise DataError(
        f"{source}: column {column!r}: median step {step:.6g} s ({1 / step:.3g} Hz); expected a "
        f"sample rate between {MIN_RATE_HZ:g} Hz and {MAX_RATE_HZ:g} Hz, time in seconds"
    )


def check_lengths(
    lengths: np.ndarray,
    stroke: tuple[float, float],
    *,
    columns: tuple[str, ...] = ENCODER_COLUMNS,
    source: str = "<memory>",
) -> None:
    """Raise if a column of strut lengths ``(N, k)`` cannot be metres for ``stroke`` [m].

    Raises
    ------
    DataError
        Naming the first bad column, its median, the stroke, the likely unit
        and ``--length-units``.
    """
    lo, hi = (float(v) for v in stroke)
    if not 0 < lo < hi:
        raise DataError(f"stroke: {stroke!r}; expected (length_min, length_max) with 0 < min < max [m]")
    span = hi - lo
    band = (lo - span, hi + span)
    lengths = np.asarray(lengths, dtype=float).reshape(len(lengths), -1)
    for j, name in enumerate(columns):
        finite = lengths[:, j][np.isfinite(lengths[:, j])]
        if finite.size == 0:
            continue
        median = float(np.median(finite))
        if band[0] <= median <= band[1]:
            continue
        for unit, scale in LENGTH_SCALES.items():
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


def check_accel_levels(
    accels: np.ndarray,
    gravity_along_struts: np.ndarray,
    *,
    accel_units: str = "m/s2",
    volts_to_m_s2: Callable[[np.ndarray], np.ndarray] | None = None,
    columns: tuple[str, ...] = ACCEL_COLUMNS,
    source: str = "<memory>",
) -> None:
    """Raise if an accelerometer column's rest level is in another unit or flipped.

    Parameters
    ----------
    accels
        ``(N, k)`` raw accelerometer columns in ``accel_units``.
    gravity_along_struts
        ``(k,)`` what each sensor reads at rest [m/s²]: the specific force
        ``-u_i · g`` along strut ``i``'s axis.
    accel_units
        The declared unit: ``"m/s2"``, ``"g"`` or ``"V"``.
    volts_to_m_s2
        Converter of a ``(k,)`` array of volts (one per column) to m/s², for
        the ``V`` hypothesis; ``None`` skips that hypothesis.

    Raises
    ------
    DataError
        Naming the first bad column, its rest level, the expected one, the
        likely unit (or the flipped axis) and ``--accel-units``.
    """
    accels = np.asarray(accels, dtype=float).reshape(len(accels), -1)
    expected = np.asarray(gravity_along_struts, dtype=float).reshape(-1)
    if expected.shape[0] != accels.shape[1]:
        raise DataError(f"gravity_along_struts: shape {expected.shape}; expected "
                        f"({accels.shape[1]},), one per accelerometer column")
    levels = np.array([np.median(c[np.isfinite(c)]) if np.isfinite(c).any() else np.nan
                       for c in accels.T])
    as_m_s2: dict[str, np.ndarray] = {"m/s2": levels, "g": levels * STANDARD_GRAVITY}
    if volts_to_m_s2 is not None:
        as_m_s2["V"] = np.asarray(volts_to_m_s2(levels), dtype=float)
    if accel_units not in as_m_s2:
        raise DataError(f"accel_units: {accel_units!r}; expected one of {tuple(as_m_s2)}")
    tolerance = np.maximum(ACCEL_TOLERANCE * np.abs(expected), ACCEL_FLOOR)
    for j, name in enumerate(columns):
        if not np.isfinite(levels[j]) or abs(expected[j]) < 2 * tolerance[j]:
            continue  # a near-horizontal strut cannot tell units or sign apart

        def matches(value: float, j: int = j) -> bool:
            return bool(abs(value - expected[j]) <= tolerance[j])

        declared = float(as_m_s2[accel_units][j])
        if matches(declared):
            continue
        where = (f"{source}: column {name!r}: rest level {levels[j]:.4g} {accel_units}; gravity "
                 f"along the strut gives {expected[j]:.4g} m/s2")
        if matches(-declared):
            raise DataError(f"{where}: opposite sign, a flipped sensor axis; mount it the other "
                            f"way or negate the column (expected the sign of gravity along the strut)")
        for unit, values in as_m_s2.items():
            if unit != accel_units and matches(float(values[j])):
                raise DataError(f"{where}: it looks like {unit}: use --accel-units {unit}")


def check_units(
    t: np.ndarray,
    encoders: np.ndarray,
    accels: np.ndarray,
    *,
    stroke: tuple[float, float],
    gravity_along_struts: np.ndarray | None = None,
    accel_units: str = "m/s2",
    volts_to_m_s2: Callable[[np.ndarray], np.ndarray] | None = None,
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
        check_accel_levels(accels, gravity_along_struts, accel_units=accel_units,
                           volts_to_m_s2=volts_to_m_s2, source=source)
