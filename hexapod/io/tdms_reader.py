"""TDMS files (NI LabVIEW, NI DAQmx) read as channels, with npTDMS (the ``tdms`` extra).

A TDMS file holds groups of channels; a channel is named ``Group/Channel``
here (or by its bare name where no other group has one of that name). Its
unit is its ``unit_string`` property; its time base, for a waveform channel,
``wf_start_offset + k * wf_increment`` [s] (npTDMS's ``time_track``).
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


def _time(channel: Any) -> np.ndarray | None:
    if "wf_increment" not in channel.properties:
        return None
    return np.asarray(channel.time_track(), dtype=float)


@contextlib.contextmanager
def open_tdms(path: str | os.PathLike[str]) -> Iterator[tuple[list[str], Loader]]:
    """The channel names of a ``.tdms`` file and a loader of one (:class:`~hexapod.io.channels.Channel`).

    Raises
    ------
    DataError
        The file cannot be read as TDMS.
    ConfigError
        npTDMS is not installed (``pip install hexapod-pose[tdms]``).
    """
    nptdms = require("tdms")
    source = Path(path).name
    with Path(path).open("rb") as handle:
        # npTDMS reads a file without TDMS segments as an empty one: say what it is instead.
        if handle.read(4) != b"TDSm":
            raise DataError(f"{source}: cannot read as TDMS (no 'TDSm' segment lead-in at its "
                            f"start); expected a TDMS file")
    try:
        tdms = nptdms.TdmsFile.read(Path(path))
    except Exception as exc:  # npTDMS raises ValueError, KeyError, struct.error ... on bad files
        raise DataError(f"{source}: cannot read as TDMS ({type(exc).__name__}: {exc})") from None
    by_name: dict[str, Any] = {}
    bare: dict[str, list[Any]] = {}
    for group in tdms.groups():
        for channel in group.channels():
            by_name[f"{group.name}/{channel.name}"] = channel
            bare.setdefault(channel.name, []).append(channel)
    for name, found in bare.items():
        # A bare name stands for its channel only when no other group has one so named.
        if len(found) == 1 and name not in by_name:
            by_name[name] = found[0]

    def load(name: str) -> Channel:
        channel = by_name[name]
        unit = channel.properties.get("unit_string")
        return Channel(np.asarray(channel[:]), None if unit is None else str(unit), _time(channel))

    yield list(by_name), load


__all__ = ["open_tdms"]
