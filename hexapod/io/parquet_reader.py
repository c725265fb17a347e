"""Parquet files read as channels or as a whole table, with pyarrow (the ``parquet`` extra).

A column is a channel, named by its column name; its unit is the field's
metadata ``unit`` (or ``units``), as :mod:`hexapod.io.parquet_writer` writes
it. Parquet keeps no time base of its own: ``t`` is a column.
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


def _open(path: str | os.PathLike[str]) -> Any:
    pq = require("parquet")
    try:
        return pq.ParquetFile(Path(path))
    except Exception as exc:  # pyarrow raises ArrowInvalid, OSError ... on bad files
        raise DataError(f"{Path(path).name}: cannot read as Parquet ({type(exc).__name__}: {exc})") from None


def _unit(field: Any) -> str | None:
    metadata = field.metadata or {}
    for key in (b"unit", b"units"):
        if key in metadata:
            return metadata[key].decode("utf-8", "replace")
    return None


def _values(parquet: Any, name: str) -> np.ndarray:
    column = parquet.read(columns=[name]).column(0)
    # Nulls become NaN (a float column) so the reader names their rows as it names NaN.
    return np.asarray(column.to_numpy(zero_copy_only=False))


@contextlib.contextmanager
def open_parquet(path: str | os.PathLike[str]) -> Iterator[tuple[list[str], Loader]]:
    """The column names of a ``.parquet`` file and a loader of one (:class:`~hexapod.io.channels.Channel`)."""
    parquet = _open(path)
    schema = parquet.schema_arrow
    with contextlib.closing(parquet):
        def load(name: str) -> Channel:
            return Channel(_values(parquet, name), _unit(schema.field(name)))

        yield list(schema.names), load


def read_parquet_table(path: str | os.PathLike[str]) -> dict[str, np.ndarray]:
    """Every column of a ``.parquet`` file as ``(N,)`` float arrays (as :func:`hexapod.io.read_table`).

    Raises
    ------
    DataError
        Not Parquet, or a column that is not 1-D numbers (naming it).
    """
    parquet = _open(path)
    columns: dict[str, np.ndarray] = {}
    with contextlib.closing(parquet):
        for name in parquet.schema_arrow.names:
            values = _values(parquet, name)
            if values.ndim != 1 or values.dtype.kind not in "biuf":
                raise DataError(f"{Path(path)}: column {name!r} has dtype {values.dtype}; "
                                f"expected numbers")
            columns[name] = values.astype(float)
    return columns


def parquet_metadata_text(path: str | os.PathLike[str], key: str) -> str | None:
    """The key-value metadata entry ``key`` of a Parquet file's schema, or None."""
    parquet = _open(path)
    with contextlib.closing(parquet):
        metadata = parquet.schema_arrow.metadata or {}
    value = metadata.get(key.encode())
    return None if value is None else value.decode("utf-8")


__all__ = ["open_parquet", "parquet_metadata_text", "read_parquet_table"]
