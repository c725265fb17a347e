"""Channels of a DAQ file to the columns of a recording: the channel map, lengths, stated units.

A channel map says which channel of a file is which recording column::

    enc1 = "Strut1/Position"      # the model file's [channels] table
    --channels enc1=Strut1/Position,acc1=Strut1/Accel,...   # or the command line

Its keys are the recording's column names (:data:`~hexapod.io.columns.RECORDING_COLUMNS`:
``t, enc1..enc6, acc1..acc6, temp1..temp6, ref_x..ref_qw``), its values the
channel names as the format names them (``Group/Channel`` in TDMS, the
dataset path in HDF5, the channel name in MDF4, the column name in Parquet
and CSV). A column not in the map is the channel of its own name, if the
file has one; ``t`` without a channel is the time base of ``enc1``'s channel
where the format keeps one (a TDMS waveform, an MDF4 channel group's master).

Each format's reader gives the names of its channels and a loader of one
(:class:`Channel`); :func:`columns_from_channels` assembles the columns under
the CSV reader's rules: a missing channel named, a channel of another length
than ``t`` named with both lengths, non-numeric data named, and each stated
unit converted (:func:`hexapod.edge_rules.stated_unit_scale`). NaN rows are
named by :func:`hexapod.io.recording.recording_from_columns`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from estimation.errors import ConfigError, DataError
from hexapod.edge_rules import stated_unit_scale
from hexapod.io.columns import ENCODER_COLUMNS, RECORDING_COLUMNS, REQUIRED_COLUMNS


@dataclass(frozen=True, eq=False)
class Channel:
    """One channel of a file, as its format keeps it.

    Attributes
    ----------
    values
        ``(N,)`` samples, in the file's dtype.
    unit
        The unit the file states (TDMS ``unit_string``, MDF4 channel unit,
        HDF5 ``units``/``unit`` attribute, Parquet field metadata), or None.
    time
        ``(N,)`` the channel's own time base [s] where the format keeps one, else None.
    """

    values: np.ndarray
    unit: str | None = None
    time: np.ndarray | None = None


#: How the readers hand over a file: its channel names and a loader of one by name.
Loader = Callable[[str], Channel]


def check_channel_map(channels: Mapping[str, object], where: str = "channels") -> dict[str, str]:
    """``channels`` (column -> channel name) checked: known columns, non-empty names, none twice.

    Raises
    ------
    ConfigError
        Naming ``where`` and the bad key or value, and the accepted column names.
    """
    if not isinstance(channels, Mapping):
        raise ConfigError(f"{where}: a {type(channels).__name__}; expected a table column = "
                          f"\"channel name\"")
    checked: dict[str, str] = {}
    # A TOML table's key is written table.key; a command-line option's value follows it.
    sep = " " if where.startswith("--") else "."
    for column, name in channels.items():
        if column not in RECORDING_COLUMNS:
            raise ConfigError(f"{where}{sep}{column}: not a recording column; expected some of t, "
                              f"enc1..enc6, acc1..acc6, temp1..temp6, ref_x..ref_qw")
        if not isinstance(name, str) or not name.strip():
            raise ConfigError(f"{where}{sep}{column}: {name!r}; expected a channel name (non-empty text)")
        twice = [c for c, n in checked.items() if n == name]
        if twice:
            raise ConfigError(f"{where}{sep}{column}: channel {name!r} is also {twice[0]}; expected "
                              f"one column per channel")
        checked[str(column)] = name
    return checked


def parse_channel_map(text: str, where: str = "--channels") -> dict[str, str]:
    """``"enc1=Strut1/Position,acc1=Strut1/Accel"`` as a checked map (:func:`check_channel_map`)."""
    pairs: dict[str, str] = {}
    for item in (part.strip() for part in str(text).split(",")):
        if not item:
            continue
        column, sep, name = item.partition("=")
        if not sep:
            raise ConfigError(f"{where}: {item!r}; expected COLUMN=CHANNEL pairs separated by "
                              f"commas (enc1=Strut1/Position,acc1=Strut1/Accel)")
        if column.strip() in pairs:
            raise ConfigError(f"{where}: column {column.strip()!r} given twice")
        pairs[column.strip()] = name.strip()
    return check_channel_map(pairs, where)


def _preview(names: Sequence[str]) -> str:
    shown = ", ".join(repr(n) for n in list(names)[:12])
    return f"[{shown}{', ...' if len(names) > 12 else ''}] ({len(names)} channels)"


def _numeric(channel: Channel, column: str, name: str, source: str) -> np.ndarray:
    values = np.asarray(channel.values)
    if values.ndim != 1:
        raise DataError(f"{source}: channel {name!r} ({column}) has shape {values.shape}; "
                        f"expected (N,), one value per sample")
    if values.dtype.kind not in "biuf":
        raise DataError(f"{source}: channel {name!r} ({column}) holds {values.dtype} data; "
                        f"expected numbers")
    return values.astype(float)


def columns_from_channels(names: Sequence[str], load: Loader,
                          channels: Mapping[str, str] | None = None, *,
                          accel_units: str = "m/s2", source: str = "<memory>",
                          ) -> tuple[dict[str, np.ndarray], dict[str, str], dict[str, str]]:
    """The recording columns of a file: ``(columns, stated units, channel of each column)``.

    Parameters
    ----------
    names
        Every channel name of the file (as a map names them).
    load
        Loads one channel by name.
    channels
        The channel map (checked by :func:`check_channel_map`); None: every column by its name.
    accel_units
        The unit the estimator reads ``acc1..acc6`` in; a stated unit is converted to it.
    source
        The file name, for the messages.

    Returns
    -------
    tuple
        Column -> ``(N,)`` float array [s, m, ``accel_units``, °C]; column -> the unit the
        file stated for it (converted already); column -> the channel it came from.

    Raises
    ------
    DataError
        A mapped channel not in the file, a required column without a channel, a channel
        that is not 1-D numbers, of another length than ``t``, or in a unit of the wrong kind.
    """
    mapping = check_channel_map(channels or {})
    available = set(names)
    chosen: dict[str, str] = {}
    for column in RECORDING_COLUMNS:
        if column in mapping:
            if mapping[column] not in available:
                raise DataError(f"{source}: channel {mapping[column]!r} (mapped to {column}) not "
                                f"found; the file has {_preview(names)}")
            chosen[column] = mapping[column]
        elif column in available:
            chosen[column] = column
    time_from = None
    if "t" not in chosen and "enc1" in chosen:
        time_from = chosen["enc1"]
    missing = [c for c in REQUIRED_COLUMNS if c not in chosen and not (c == "t" and time_from)]
    if missing:
        raise DataError(f"{source}: column(s) {missing} have no channel; the file has "
                        f"{_preview(names)}: map them with --channels enc1=NAME,... or the model "
                        f"file's [channels] table")
    loaded = {column: load(name) for column, name in chosen.items()}
    columns: dict[str, np.ndarray] = {}
    labels = dict(chosen)
    if time_from is not None:
        time = loaded["enc1"].time
        if time is None:
            raise DataError(f"{source}: column 't' has no channel and channel {time_from!r} "
                            f"(enc1) keeps no time base; the file has {_preview(names)}: map "
                            f"one with --channels t=NAME")
        columns["t"] = np.asarray(time, dtype=float)
        labels["t"] = f"time base of {time_from}"
    # A format's own time base is in seconds (TDMS wf_increment, the MDF4 master channel).
    stated: dict[str, str] = {"t": "s"} if time_from is not None else {}
    for column, channel in loaded.items():
        values = _numeric(channel, column, chosen[column], source)
        unit = channel.unit.strip() if isinstance(channel.unit, str) else None
        if unit:
            scale, offset = stated_unit_scale(column, unit, accel_units=accel_units,
                                              channel=chosen[column], source=source)
            # Only a real conversion touches the values: a channel in SI stays bit for bit.
            if scale != 1.0:
                values = values * scale
            if offset != 0.0:
                values = values + offset
            stated[column] = unit
        columns[column] = values
    n = len(columns["t"])
    for column, values in columns.items():
        if len(values) != n:
            raise DataError(f"{source}: channel {labels[column]!r} ({column}) has {len(values)} "
                            f"samples; expected {n}, as t ({labels['t']!r})")
    with_unit = [c for c in ENCODER_COLUMNS if c in stated]
    if with_unit and len(with_unit) < len(ENCODER_COLUMNS):
        bare = [c for c in ENCODER_COLUMNS if c not in stated]
        raise DataError(f"{source}: encoder channel(s) of {bare} state no unit while those of "
                        f"{with_unit} do; expected a unit on all six or none")
    ordered = {c: columns[c] for c in RECORDING_COLUMNS if c in columns}
    return ordered, stated, labels


__all__ = ["Channel", "Loader", "check_channel_map", "columns_from_channels", "parse_channel_map"]
