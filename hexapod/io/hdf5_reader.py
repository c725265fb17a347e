"""HDF5 files read as channels, with h5py (the ``hdf5`` extra).

Every 1-D dataset is a channel, named by its path without the leading ``/``
(``Strut1/Position``); its unit is its ``units`` attribute (or ``unit``).
HDF5 keeps no time base of its own: ``t`` is a dataset.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from estimation.errors import DataError
from hexapod.io.channels import Channel, Loader
from hexapod.io.extras import require


def _unit(attrs: Any) -> str | None:
    for key in ("units", "unit"):
        if key in attrs:
            value = attrs[key]
            value = value.decode("utf-8", "replace") if isinstance(value, bytes) else value
            return str(np.asarray(value).reshape(-1)[0]) if np.ndim(value) else str(value)
    return None


@contextlib.contextmanager
def open_hdf5(path: str | os.PathLike[str]) -> Iterator[tuple[list[str], Loader]]:
    """The dataset paths of an ``.h5``/``.hdf5`` file and a loader of one
    (:class:`~hexapod.io.channels.Channel`).

    Raises
    ------
    DataError
        The file cannot be read as HDF5.
    ConfigError
        h5py is not installed (``pip install hexapod-pose[hdf5]``).
    """
    h5py = require("hdf5")
    try:
        handle = h5py.File(Path(path), "r")
    except Exception as exc:  # h5py raises OSError (not HDF5), ValueError ...
        raise DataError(f"{Path(path).name}: cannot read as HDF5 ({type(exc).__name__}: {exc})") from None
    with handle:
        names: list[str] = []
        handle.visititems(lambda name, item: names.append(name)
                          if isinstance(item, h5py.Dataset) else None)

        def load(name: str) -> Channel:
            dataset = handle[name]
            return Channel(np.asarray(dataset[()]), _unit(dataset.attrs))

        yield names, load


__all__ = ["open_hdf5"]
