"""The model file's tables of encoder corrections, read into their descriptions and checked.

``[actuators]`` (what the encoder columns are), ``[compensation.strutN]``
(backlash and lead error) and ``[calibration] length_offsets_m``. The loader
(:func:`hexapod.config.load_config`) checks them when the file is read;
:class:`hexapod.encoder_corrections.EncoderCorrections` applies them to a
recording.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from estimation.compensation import EncoderCompensation
from estimation.errors import ConfigError
from hexapod.actuators import ActuatorConvention

__all__ = ["actuators_from_table", "check_correction_tables", "compensations_from_table",
           "length_offsets_from_table"]


def actuators_from_table(table: Mapping[str, Any]) -> ActuatorConvention | None:
    """What an ``[actuators]`` table says the encoder columns are (None: absolute lengths in m)."""
    actuators = ActuatorConvention.from_dict(table) if table else None
    if actuators is not None and actuators.kind == "absolute" and actuators.units == "m":
        actuators = None
    return actuators


def compensations_from_table(table: Mapping[str, Any]) -> tuple[EncoderCompensation, ...] | None:
    """The six struts' compensation of a ``[compensation]`` table (None if it is empty)."""
    if not table:
        return None
    names = [f"strut{i}" for i in range(1, 7)]
    unknown = sorted(set(table) - set(names))
    if unknown:
        raise ConfigError(f"compensation.{unknown[0]}: unknown table; expected strut1 ... strut6")
    missing = [name for name in names if name not in table]
    if missing:
        raise ConfigError(f"compensation.{missing[0]}: missing; expected all six struts or none")
    return tuple(EncoderCompensation.from_dict(table[name], where=f"compensation.{name}")
                 for name in names)


def length_offsets_from_table(table: Mapping[str, Any]) -> np.ndarray:
    """``(6,)`` length offsets [m] of a ``[calibration]`` table (zeros without one)."""
    value = table.get("length_offsets_m", [0.0] * 6)
    try:
        offsets = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ConfigError(f"calibration.length_offsets_m: {value!r}; expected six lengths in m") \
            from None
    if offsets.shape != (6,) or not np.isfinite(offsets).all():
        raise ConfigError(f"calibration.length_offsets_m: {value!r}; expected six finite lengths in m")
    return offsets


def check_correction_tables(actuators: Mapping[str, Any], compensation: Mapping[str, Any],
                            calibration: Mapping[str, Any]) -> None:
    """Raise :class:`ConfigError` naming the key if one of the three tables is bad."""
    actuators_from_table(actuators)
    compensations_from_table(compensation)
    length_offsets_from_table(calibration)
