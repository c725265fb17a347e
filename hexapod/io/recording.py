"""The six-strut recording of the data contract, read, checked and written.

Read from CSV or ``.npz`` with the column names below, or from a DAQ format
(Parquet, TDMS, MDF4, HDF5: :mod:`hexapod.io.formats`) through a channel map,
each channel's stated unit converted to SI on reading.

Columns (one row per sample): ``t`` [s], ``enc1..enc6`` [m, strut length from
the encoder], ``acc1..acc6`` [accelerometer output along each strut axis, in
the unit the sensor configuration names: m/s² by default], optionally
``temp1..temp6`` [°C] and ``ref_x, ref_y, ref_z, ref_qx, ref_qy, ref_qz,
ref_qw`` (the reference pose base -> TCP: a laser tracker, or simulation truth).

A recording that cannot be estimated honestly is rejected here with a
:class:`~hexapod.errors.DataError` naming the file, the 1-based data row and
the column: a missing column, a NaN or infinite cell, or a time that does not
increase (a duplicated row). Real acquisition data are irregular: the time
base is judged by the estimator's own rule (:mod:`hexapod.edge_rules`), so
irregular steps and gaps, which the estimator flags and restarts across, are
accepted and reported in :attr:`Recording.notes`.
Sensor faults that leave the rest usable (a saturated accelerometer, an encoder
spike, a strut out of its stroke) are not errors of
the file: the estimator flags those samples.
"""

from __future__ import annotations

import functools
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from estimation.errors import DataError
from hexapod.edge_rules.time_base import TimeRules, check_time
from hexapod.io.columns import (
    ACCEL_COLUMNS,
    ENCODER_COLUMNS,
    REFERENCE_COLUMNS,
    REQUIRED_COLUMNS,
    TEMPERATURE_COLUMNS,
)
from hexapod.io.formats import read_channel_columns
from hexapod.io.metadata import make_metadata
from hexapod.io.tables import read_table, write_table_atomic


@dataclass(frozen=True, eq=False)
class Recording:
    """Six-strut sensor streams, time-aligned, SI units except ``accels``.

    Attributes
    ----------
    t
        ``(N,)`` sample times [s], strictly increasing.
    encoders
        ``(N, 6)`` encoder strut lengths [m].
    accels
        ``(N, 6)`` accelerometer outputs along each strut [m/s², or the
        unit of the sensor configuration].
    temperatures
        ``(N, 6)`` sensor temperatures [°C], or ``None``.
    reference
        ``(N, 7)`` reference TCP poses XYZQUAT (base -> TCP), or ``None``.
    source
        Where the data came from (file name or ``"simulation"``), used in
        error messages.
    notes
        What the reader accepted but the user should know (gaps in the time
        base), one line each.
    stated_units
        Column -> the unit its file stated for it (a DAQ format's channel
        metadata), already converted on reading; empty for CSV and ``.npz``.
    """

    t: np.ndarray
    encoders: np.ndarray
    accels: np.ndarray
    temperatures: np.ndarray | None = None
    reference: np.ndarray | None = None
    source: str = "<memory>"
    notes: tuple[str, ...] = field(default=(), compare=False)
    stated_units: Mapping[str, str] = field(default_factory=dict, compare=False)

    def __post_init__(self) -> None:
        n = np.shape(self.t)[0] if np.ndim(self.t) == 1 else -1
        if n < 0:
            raise DataError(f"{self.source}: t has shape {np.shape(self.t)}; expected (N,)")
        for name, width in (("encoders", 6), ("accels", 6), ("temperatures", 6), ("reference", 7)):
            value = getattr(self, name)
            if value is None:
                continue
            array = _floats(value, name, self.source).copy()
            if array.shape != (n, width):
                raise DataError(
                    f"{self.source}: {name} has shape {array.shape}; expected ({n}, {width})"
                )
            array.flags.writeable = False
            object.__setattr__(self, name, array)
        t = _floats(self.t, "t", self.source).copy()
        t.flags.writeable = False
        object.__setattr__(self, "t", t)

    def __len__(self) -> int:
        return int(self.t.shape[0])

    @functools.cached_property
    def dt(self) -> float:
        """Median sample period [s]."""
        return float(np.median(np.diff(self.t))) if len(self) > 1 else float("nan")

    @property
    def steps(self) -> np.ndarray:
        """``(N - 1,)`` per-sample time steps ``t[k + 1] - t[k]`` [s] (irregular in real data)."""
        return np.diff(self.t)

    def slice(self, start: int, stop: int) -> Recording:
        """Return rows ``start:stop`` as a new recording."""
        pick = slice(start, stop)
        return Recording(
            t=self.t[pick],
            encoders=self.encoders[pick],
            accels=self.accels[pick],
            temperatures=None if self.temperatures is None else self.temperatures[pick],
            reference=None if self.reference is None else self.reference[pick],
            source=self.source,
            notes=self.notes,
            stated_units=self.stated_units,
        )

    def to_columns(self) -> dict[str, np.ndarray]:
        """Return the recording as named ``(N,)`` columns of the data contract."""
        columns: dict[str, np.ndarray] = {"t": self.t}
        columns.update({name: self.encoders[:, j] for j, name in enumerate(ENCODER_COLUMNS)})
        columns.update({name: self.accels[:, j] for j, name in enumerate(ACCEL_COLUMNS)})
        if self.temperatures is not None:
            columns.update(
                {name: self.temperatures[:, j] for j, name in enumerate(TEMPERATURE_COLUMNS)}
            )
        if self.reference is not None:
            columns.update({name: self.reference[:, j] for j, name in enumerate(REFERENCE_COLUMNS)})
        return columns


def _optional_group(
    table: dict[str, np.ndarray], names: tuple[str, ...], source: str
) -> np.ndarray | None:
    present = [name for name in names if name in table]
    if not present:
        return None
    missing = [name for name in names if name not in table]
    if missing:
        raise DataError(
            f"{source}: column(s) {missing} missing; {names[0]}..{names[-1]} come all or none"
        )
    return np.column_stack([table[name] for name in names])


def _floats(value: Any, name: str, source: str) -> np.ndarray:
    if np.iscomplexobj(value):  # float() of a complex drops its imaginary part, with a warning
        raise DataError(f"{source}: column {name!r} holds complex numbers; expected real numbers")
    try:
        return np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise DataError(f"{source}: column {name!r} is not numeric ({type(value).__name__}); "
                        f"expected an (N,) array of numbers") from None


def _check_finite(table: dict[str, np.ndarray], names: list[str], source: str,
                  labels: Mapping[str, str]) -> None:
    for name in names:
        bad = np.flatnonzero(~np.isfinite(table[name]))
        if bad.size:
            channel = f" (channel {labels[name]!r})" if labels.get(name, name) != name else ""
            raise DataError(
                f"{source}: row {bad[0] + 1}, column {name!r}{channel}: {table[name][bad[0]]} sample; "
                f"expected a finite number ({bad.size} such row(s) in this column)"
            )


def recording_from_columns(
    table: dict[str, np.ndarray],
    source: str = "<memory>",
    *,
    rules: TimeRules | None = None,
    labels: Mapping[str, str] | None = None,
    stated_units: Mapping[str, str] | None = None,
) -> Recording:
    """Build and check a :class:`Recording` from named ``(N,)`` columns.

    Extra columns are ignored, and named in ``Recording.notes``. The time base is judged by
    :func:`hexapod.edge_rules.check_time` with ``rules`` (default: the shipped
    model file's, as the estimator judges it); irregular steps and gaps are
    accepted and described in ``Recording.notes``. ``labels``: column -> the
    file's channel it came from, named in the messages; ``stated_units``: as
    :attr:`Recording.stated_units`.
    """
    if not isinstance(table, Mapping):
        raise DataError(f"{source}: table is a {type(table).__name__}; expected a mapping "
                        f"column name -> (N,) array")
    table = {str(name): _floats(value, str(name), source) for name, value in table.items()}
    missing = [name for name in REQUIRED_COLUMNS if name not in table]
    if missing:
        raise DataError(
            f"{source}: column(s) {missing} missing; a recording needs {REQUIRED_COLUMNS[0]}, "
            f"enc1..enc6, acc1..acc6"
        )
    temperatures = _optional_group(table, TEMPERATURE_COLUMNS, source)
    reference = _optional_group(table, REFERENCE_COLUMNS, source)
    used = [*REQUIRED_COLUMNS]
    used += list(TEMPERATURE_COLUMNS) if temperatures is not None else []
    used += list(REFERENCE_COLUMNS) if reference is not None else []
    _check_finite(table, used, source, labels or {})
    t = np.asarray(table["t"], dtype=float)
    time_base = check_time(t, source, rules=rules)
    if reference is not None:
        norms = np.linalg.norm(reference[:, 3:], axis=1)
        bad = np.flatnonzero(np.abs(norms - 1.0) > 1e-6)
        if bad.size:
            raise DataError(
                f"{source}: row {bad[0] + 1}, columns 'ref_qx..ref_qw': quaternion norm "
                f"{norms[bad[0]]:.9g}; expected 1 within 1e-6"
            )
    notes = time_base.notes(source)
    known = {*REQUIRED_COLUMNS, *TEMPERATURE_COLUMNS, *REFERENCE_COLUMNS}
    ignored = [name for name in table if name not in known]
    if ignored:
        # Said, not refused: a DAQ file carries channels of its own; a misspelt one (tmp1 for
        # temp1, a seventh strut) is then visible instead of silently dropped.
        notes = (*notes, f"{source}: column(s) {', '.join(ignored[:8])}"
                         f"{' ...' if len(ignored) > 8 else ''} not part of a recording, ignored "
                         f"(a recording's columns: t, enc1..6, acc1..6, temp1..6, ref_x..ref_qw)")
    return Recording(
        t=t,
        encoders=np.column_stack([table[name] for name in ENCODER_COLUMNS]),
        accels=np.column_stack([table[name] for name in ACCEL_COLUMNS]),
        temperatures=temperatures,
        reference=reference,
        source=source,
        notes=notes,
        stated_units=dict(stated_units or {}),
    )


def read_recording(
    path: str | os.PathLike[str],
    *,
    rules: TimeRules | None = None,
    channels: Mapping[str, str] | None = None,
    accel_units: str = "m/s2",
) -> Recording:
    """Read and check a six-strut recording: CSV, ``.npz``, Parquet, TDMS, MDF4 or HDF5.

    The reader is chosen by the suffix (:data:`hexapod.io.formats.READERS`:
    ``.csv``, ``.npz``, ``.parquet``, ``.tdms``, ``.mf4``/``.mdf``,
    ``.h5``/``.hdf5``); the DAQ formats' libraries are optional extras.

    Parameters
    ----------
    path
        The recording file.
    rules
        The time rules of the model file the recording will be estimated
        with (default: the shipped file's); see :func:`recording_from_columns`.
    channels
        Recording column -> the file's channel name (``{"enc1":
        "Strut1/Position"}``, :mod:`hexapod.io.channels`); a column not in it
        is the channel of its own name.
    accel_units
        The unit the estimator reads ``acc1..acc6`` in (``m/s2``, ``g``,
        ``V``): a channel whose file states its unit is converted to it, as
        ``t`` to s, lengths to m and temperatures to °C
        (:func:`hexapod.edge_rules.stated_unit_scale`); channels without a
        stated unit are read as they are.

    Raises
    ------
    DataError
        Naming the file, the 1-based data row, the column and its channel:
        an unreadable cell, a missing column or channel, a channel of
        another length, a unit of the wrong kind or unknown, NaN/inf, a
        non-increasing time or duplicated row (see
        :func:`hexapod.edge_rules.check_time`), a bad reference quaternion.
    ConfigError
        The format's library is not installed (naming its extra).
    """
    is_path = isinstance(path, (str, os.PathLike))
    if not is_path or (Path(path).suffix.lower() in (".csv", ".npz") and not channels):
        table = read_table(path)
        return recording_from_columns(table, Path(path).name, rules=rules)
    columns, stated, labels = read_channel_columns(path, channels, accel_units=accel_units)
    return recording_from_columns(columns, Path(path).name, rules=rules, labels=labels,
                                  stated_units=stated)


def recording_units(accel_unit: str = "m/s2") -> dict[str, tuple[str, str]]:
    """Column name -> ``(unit, description)`` of the recording format (for the metadata)."""
    units: dict[str, tuple[str, str]] = {"t": ("s", "sample time")}
    units.update({c: ("m", f"strut {i + 1} length from the encoder")
                  for i, c in enumerate(ENCODER_COLUMNS)})
    units.update({c: (accel_unit, f"strut {i + 1} accelerometer output along the strut axis")
                  for i, c in enumerate(ACCEL_COLUMNS)})
    units.update({c: ("degC", f"strut {i + 1} sensor temperature")
                  for i, c in enumerate(TEMPERATURE_COLUMNS)})
    units.update({c: ("m" if i < 3 else "", "reference pose base -> TCP, XYZQUAT")
                  for i, c in enumerate(REFERENCE_COLUMNS)})
    return units


def write_recording(
    path: str | os.PathLike[str],
    recording: Recording,
    *,
    command: str | None = None,
    accel_unit: str = "m/s2",
    extra: Mapping[str, Any] | None = None,
) -> Path:
    """Write ``recording`` atomically in the data-contract format; return the path.

    The metadata (sidecar ``<path>.json`` of a CSV, entry of an ``.npz``)
    records ``command``, the units of every column (``accel_unit`` for
    ``acc1..acc6``) and ``extra``.
    """
    if not isinstance(recording, Recording):
        raise DataError(f"recording: a {type(recording).__name__}; expected a hexapod.io.Recording")
    columns = recording.to_columns()
    units = recording_units(accel_unit)
    metadata = make_metadata("recording", {name: units[name] for name in columns},
                             command=command, extra=extra)
    return write_table_atomic(path, columns, metadata=metadata)
