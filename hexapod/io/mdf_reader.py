"""ASAM MDF4 (and MDF3) files read as channels, with asammdf (the ``mdf`` extra).

Most industrial DAQ systems write MDF. A channel is named by its channel
name; its unit is the channel's unit (after the file's conversion rule,
which asammdf applies); its time base is its channel group's master channel [s].
A name in more than one channel group is an error naming the groups: rename
the channel or export the one group.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from estimation.errors import DataError
from hexapod.io.channels import Channel, Loader
from hexapod.io.extras import require


@contextlib.contextmanager
def open_mdf(path: str | os.PathLike[str]) -> Iterator[tuple[list[str], Loader]]:
    """The channel names of an ``.mf4``/``.mdf`` file and a loader of one
    (:class:`~hexapod.io.channels.Channel`).

    Raises
    ------
    DataError
        The file cannot be read as MDF; a channel name in several groups.
    ConfigError
        asammdf is not installed (``pip install hexapod-pose[mdf]``).
    """
    asammdf = require("mdf")
    source = Path(path).name
    try:
        mdf = asammdf.MDF(Path(path))
    except Exception as exc:  # asammdf raises MdfException, ValueError, OSError ... on bad files
        raise DataError(f"{source}: cannot read as MDF ({type(exc).__name__}: {exc})") from None
    try:
        def load(name: str) -> Channel:
            where = mdf.channels_db[name]
            if len(where) > 1:
                groups = sorted({group for group, _ in where})
                raise DataError(f"{source}: channel {name!r} is in channel groups {groups}; "
                                f"expected one channel of that name")
            group, index = where[0]
            signal = mdf.get(name, group=group, index=index)
            return Channel(np.asarray(signal.samples), str(signal.unit or "") or None,
                           np.asarray(signal.timestamps, dtype=float))

        yield list(mdf.channels_db), load
    finally:
        mdf.close()


__all__ = ["open_mdf"]
