"""Which reader reads a recording file: by its suffix, each DAQ format under the same rules.

======================  ======================  ==========================================
suffix                  format (library)        channel names; units; time base
======================  ======================  ==========================================
``.csv``                CSV                     header names; no units; ``t`` a column
``.npz``                numpy archive           array names; no units; ``t`` an array
``.parquet``            Parquet (pyarrow)       column names; field metadata ``unit``
``.tdms``               TDMS (npTDMS)           ``Group/Channel``; ``unit_string``; waveform
``.mf4``, ``.mdf``      ASAM MDF (asammdf)      channel names; channel unit; group master
``.h5``, ``.hdf5``      HDF5 (h5py)             dataset paths; attribute ``units``/``unit``
======================  ======================  ==========================================

:func:`read_channel_columns` reads any of them through a channel map into the
recording's columns (:func:`hexapod.io.channels.columns_from_channels`).
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Callable, Iterator, Mapping
from pathlib import Path

import numpy as np

from estimation.errors import DataError
from hexapod.io.channels import Channel, Loader, columns_from_channels
from hexapod.io.hdf5_reader import open_hdf5
from hexapod.io.mdf_reader import open_mdf
from hexapod.io.parquet_reader import open_parquet
from hexapod.io.tables import read_table
from hexapod.io.tdms_reader import open_tdms

Opener = Callable[[str | os.PathLike[str]], contextlib.AbstractContextManager[tuple[list[str], Loader]]]


@contextlib.contextmanager
def _open_table(path: str | os.PathLike[str]) -> Iterator[tuple[list[str], Loader]]:
    table = read_table(path)
    yield list(table), lambda name: Channel(table[name])


#: Suffix -> the opener of its channels.
READERS: dict[str, Opener] = {
    ".csv": _open_table,
    ".npz": _open_table,
    ".parquet": open_parquet,
    ".tdms": open_tdms,
    ".mf4": open_mdf,
    ".mdf": open_mdf,
    ".h5": open_hdf5,
    ".hdf5": open_hdf5,
}
#: Every suffix a recording may have.
RECORDING_SUFFIXES: tuple[str, ...] = tuple(READERS)


def read_channel_columns(path: str | os.PathLike[str], channels: Mapping[str, str] | None = None,
                         *, accel_units: str = "m/s2"
                         ) -> tuple[dict[str, np.ndarray], dict[str, str], dict[str, str]]:
    """The recording columns of the file ``path``: ``(columns, stated units, channel of each)``.

    See :func:`hexapod.io.channels.columns_from_channels`; the reader is chosen by the
    suffix (:data:`READERS`).

    Raises
    ------
    DataError
        An unknown suffix, no such file, and every error of the reader and the channel map.
    ConfigError
        The format's library is not installed (naming the extra that installs it).
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in READERS:
        raise DataError(f"{path}: unknown recording format {suffix or '(no suffix)'!r}; expected "
                        f"one of {RECORDING_SUFFIXES}")
    if path.is_dir():
        raise DataError(f"{path}: is a folder; expected a {suffix} file")
    if not path.is_file():
        raise DataError(f"{path}: no such file")
    with READERS[suffix](path) as (names, load):
        return columns_from_channels(names, load, channels, accel_units=accel_units,
                                     source=path.name)


__all__ = ["READERS", "RECORDING_SUFFIXES", "read_channel_columns"]
