"""A Parquet table written row group by row group, its metadata inside the file.

:class:`ParquetTableWriter` is the Parquet form of
:class:`hexapod.io.table_writer.CsvTableWriter`: each block of rows is one
row group, written as it comes into a hidden temporary file that replaces
the target only when the ``with`` block ends without an error, so a long run
is never held in memory and never left half written. Every column is
float64, as the CSV's cells are (``flags`` too: the same columns as the
CSV); each field's metadata holds its ``unit`` and ``description``, and the
file's key-value metadata holds the whole metadata JSON
(:mod:`hexapod.io.metadata`) under :data:`PARQUET_METADATA_KEY`, where a CSV
has its sidecar.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Mapping
from pathlib import Path
from types import TracebackType
from typing import Any

import numpy as np

from estimation.errors import DataError
from hexapod.io.extras import require
from hexapod.io.metadata import PARQUET_METADATA_KEY, metadata_json
from hexapod.io.safe_write import atomic_write


class ParquetTableWriter:
    """Write a Parquet table of named float columns in row groups, all or nothing.

    Parameters
    ----------
    path
        Target ``.parquet``; its folder must exist.
    names
        Column names, in order.
    metadata
        From :func:`hexapod.io.metadata.make_metadata`: its ``columns`` units go to the
        fields' metadata, the whole of it to the file's key-value metadata.

    Use as a context manager; :meth:`write` takes each block (one row group).
    """

    def __init__(self, path: str | os.PathLike[str], names: list[str],
                 metadata: Mapping[str, Any]) -> None:
        self.path = Path(path)
        if self.path.suffix.lower() != ".parquet":
            raise DataError(f"{self.path}: suffix {self.path.suffix!r}; expected .parquet")
        self.names = list(names)
        self.rows = 0
        require("parquet")
        import pyarrow

        self._pa = pyarrow
        described = metadata.get("columns", {})
        fields = [self._pa.field(name, self._pa.float64(), metadata={
            "unit": str(described.get(name, {}).get("unit", "")),
            "description": str(described.get(name, {}).get("description", ""))})
            for name in self.names]
        self.schema = self._pa.schema(fields, metadata={PARQUET_METADATA_KEY: metadata_json(metadata)})
        self._stack = contextlib.ExitStack()
        self._writer: Any = None

    def __enter__(self) -> ParquetTableWriter:
        pq = require("parquet")
        handle = self._stack.enter_context(atomic_write(self.path, "wb"))
        self._writer = pq.ParquetWriter(handle, self.schema)
        self._stack.callback(self._writer.close)
        return self

    def write(self, columns: Mapping[str, np.ndarray]) -> None:
        """Append a block as one row group: ``columns`` maps every name to an ``(m,)`` array."""
        if self._writer is None:
            raise DataError(f"{self.path}: write() outside the writer's with block")
        missing = [name for name in self.names if name not in columns]
        if missing:
            raise DataError(f"{self.path}: block without column(s) {missing}")
        arrays = [self._pa.array(np.asarray(columns[name], dtype=float), type=self._pa.float64())
                  for name in self.names]
        self._writer.write_table(self._pa.Table.from_arrays(arrays, schema=self.schema))
        self.rows += len(arrays[0]) if arrays else 0

    def __exit__(self, kind: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self._writer = None
        self._stack.__exit__(kind, exc, tb)


__all__ = ["ParquetTableWriter"]
