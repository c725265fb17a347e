"""Recordings written as a DAQ's software writes them (TDMS, MDF4, HDF5, Parquet), for the tests.

:func:`write_daq` writes a recording's columns under the channel names a
bench's software would give them (``Strut3/Position``, ...) with each
channel's unit in the format's own metadata, and returns the channel map
that reads them back. Every channel is stored as float64, so a round trip is
exact to the bit.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np

#: The unit of each kind of column, as the files state it.
UNITS = {"t": "s", "enc": "m", "acc": "m/s^2", "temp": "degC", "ref_x": "m", "ref_y": "m",
         "ref_z": "m"}


def unit_of(column: str) -> str | None:
    """The unit a test file states for ``column`` (None for the quaternion components)."""
    for prefix, unit in UNITS.items():
        if column == prefix or (column.startswith(prefix) and column[len(prefix):].isdigit()):
            return unit
    return UNITS.get(column)


def channel_name(column: str, fmt: str) -> str:
    """The DAQ's name of ``column`` in format ``fmt``: grouped for TDMS/HDF5, flat for MDF/Parquet."""
    kinds = {"enc": "Position", "acc": "Accel", "temp": "Temperature"}
    sep = "_" if fmt in ("mdf", "parquet") else "/"
    for prefix, kind in kinds.items():
        if column.startswith(prefix):
            return f"Strut{column[len(prefix):]}{sep}{kind}"
    if column == "t":
        return f"Time{sep}t"
    return f"Reference{sep}{column[4:]}"


def write_daq(path: Path, columns: Mapping[str, np.ndarray], fmt: str, *,
              units: Mapping[str, str | None] | None = None, time_channel: bool = True
              ) -> dict[str, str]:
    """Write ``columns`` (recording column -> ``(N,)``) to ``path`` in ``fmt``; return the map.

    ``units`` overrides the unit stated per column (None: no unit). ``time_channel``
    False leaves ``t`` out of a TDMS file (its waveform properties give it) or MDF4 file
    (its master channel gives it).
    """
    stated = {c: unit_of(c) for c in columns}
    stated.update(units or {})
    names = {c: channel_name(c, fmt) for c in columns}
    data = {c: np.asarray(v, dtype=np.float64) for c, v in columns.items()}
    if fmt == "tdms":
        from nptdms import ChannelObject, TdmsWriter

        t = data["t"]
        objects = []
        for c, values in data.items():
            if c == "t" and not time_channel:
                continue
            group, name = names[c].split("/")
            props = {} if stated[c] is None else {"unit_string": stated[c]}
            if not time_channel:
                props.update(wf_start_offset=float(t[0]), wf_increment=float(t[1] - t[0]))
            objects.append(ChannelObject(group, name, values, properties=props))
        with TdmsWriter(path) as writer:
            writer.write_segment(objects)
    elif fmt == "mdf":
        from asammdf import MDF, Signal

        mdf = MDF(version="4.10")
        signals = [Signal(samples=v, timestamps=data["t"], name=names[c], unit=stated[c] or "")
                   for c, v in data.items() if c != "t" or time_channel]
        mdf.append(signals)
        mdf.save(path, overwrite=True)
        mdf.close()
    elif fmt == "hdf5":
        import h5py

        with h5py.File(path, "w") as handle:
            for c, values in data.items():
                handle[names[c]] = values
                if stated[c] is not None:
                    handle[names[c]].attrs["units"] = stated[c]
    elif fmt == "parquet":
        import pyarrow as pa
        import pyarrow.parquet as pq

        fields = [pa.field(names[c], pa.float64(),
                           metadata=None if stated[c] is None else {"unit": stated[c]})
                  for c in data]
        table = pa.Table.from_arrays([pa.array(v) for v in data.values()], schema=pa.schema(fields))
        pq.write_table(table, path, row_group_size=65536)  # as hexapod.io writes it
    else:
        raise ValueError(fmt)
    if not time_channel:
        names.pop("t")
    return names


SUFFIX = {"tdms": ".tdms", "mdf": ".mf4", "hdf5": ".h5", "parquet": ".parquet"}
