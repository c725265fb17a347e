"""Reader of the single-strut recording format: ``t, encoder, accel[, temperature][, reference]``."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hexapod.edge_rules import LENGTH_UNITS, RECORDING_LENGTH_UNITS, TIME_UNITS
from hexapod.errors import DataError
from hexapod.io.tables import read_table

__all__ = ["StrutRecording", "read_strut_recording"]

REQUIRED = ("t", "encoder", "accel")
OPTIONAL = ("temperature", "reference")


@dataclass(frozen=True)
class StrutRecording:
    """One strut's recording, all ``(N,)``: ``t`` [s], ``encoder`` [m], ``accel`` (unit
    set by the config), optional ``temperature`` [°C] and ``reference`` [m]."""

    t: np.ndarray
    encoder: np.ndarray
    accel: np.ndarray
    temperature: np.ndarray | None = None
    reference: np.ndarray | None = None


def read_strut_recording(path: str | os.PathLike[str], *, time_units: str = "s",
                         length_units: str = "m") -> StrutRecording:
    """Read a single-strut ``.csv`` or ``.npz`` recording.

    ``t`` must be finite; NaN in ``encoder`` or ``accel`` is kept as a
    missing sample (the filter skips and flags it). Unknown columns raise,
    so that a misspelt ``temperature`` is not silently ignored.

    Parameters
    ----------
    path
        The file.
    time_units, length_units
        Units of ``t`` (``"s"``, ``"ms"``, ``"us"``) and of ``encoder`` and
        ``reference`` (``"m"``, ``"mm"``, ``"um"``), converted to SI here
        (:func:`hexapod.edge_rules.check_time_unit` then tells whether the
        result is plausible).

    Raises
    ------
    DataError
        Missing file or column, unknown column, NaN time or temperature, an
        unknown unit name.
    """
    if time_units not in TIME_UNITS:
        raise DataError(f"time_units: {time_units!r}; expected one of {tuple(TIME_UNITS)}")
    if length_units not in RECORDING_LENGTH_UNITS:
        raise DataError(f"length_units: {length_units!r}; expected one of {RECORDING_LENGTH_UNITS}")
    path = Path(path)
    columns = read_table(path)
    missing = [name for name in REQUIRED if name not in columns]
    if missing:
        raise DataError(f"{path}: missing column {missing[0]!r}; expected columns "
                        f"{', '.join(REQUIRED)}[, {', '.join(OPTIONAL)}]")
    unknown = [name for name in columns if name not in REQUIRED + OPTIONAL]
    if unknown:
        raise DataError(f"{path}: unknown column {unknown[0]!r}; expected "
                        f"{', '.join(REQUIRED + OPTIONAL)}")
    for name in ("t", "temperature"):
        if name in columns and not np.all(np.isfinite(columns[name])):
            row = int(np.argmax(~np.isfinite(columns[name])))
            raise DataError(f"{path}: row {row + 1}, column {name!r}: "
                            f"{columns[name][row]}; expected a finite value")
    t = columns["t"] * TIME_UNITS[time_units]
    scale = LENGTH_UNITS[length_units]
    reference = columns.get("reference")
    return StrutRecording(t=t, encoder=columns["encoder"] * scale, accel=columns["accel"],
                          temperature=columns.get("temperature"),
                          reference=None if reference is None else reference * scale)
