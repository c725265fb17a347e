"""A CSV table written block by block: for results too long to hold in memory at once.

:class:`CsvTableWriter` is :func:`hexapod.io.tables.write_table_atomic` for a
table that arrives in pieces: the header first, then each block of rows as it
comes, all into the same hidden temporary file, which replaces the target
only when the ``with`` block ends without an error (a failure or a signal
leaves no partial file and any previous file untouched); the metadata
sidecar follows. Rows are written with 17 significant digits, as the
whole-table writer writes them, so the two give the same bytes.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Mapping
from pathlib import Path
from types import TracebackType
from typing import IO, Any

import numpy as np

from estimation.errors import DataError
from hexapod.io.metadata import metadata_json, sidecar_path
from hexapod.io.safe_write import atomic_write

#: Rows formatted per string operation (bounds the text held at once, ~20 MB).
_ROWS_PER_FORMAT = 16384


class CsvTableWriter:
    """Write a CSV table of named float columns in blocks, all or nothing.

    Parameters
    ----------
    path
        Target ``.csv``; its folder must exist.
    names
        Column names, in order.
    metadata
        From :func:`hexapod.io.metadata.make_metadata`, written to the
        sidecar ``<path>.json`` when the table is complete.

    Use as a context manager; :meth:`write` takes each block.
    """

    def __init__(self, path: str | os.PathLike[str], names: list[str],
                 metadata: Mapping[str, Any]) -> None:
        self.path = Path(path)
        if self.path.suffix.lower() != ".csv":
            raise DataError(f"{self.path}: suffix {self.path.suffix!r}; a table written in "
                            "blocks is a .csv")
        self.names = list(names)
        self.metadata = metadata
        self.rows = 0
        self._stack = contextlib.ExitStack()
        self._handle: IO[str] | None = None
        self._format = ",".join(["%.17g"] * len(self.names)) + "\n"

    def __enter__(self) -> CsvTableWriter:
        self._handle = self._stack.enter_context(atomic_write(self.path, "w"))
        self._handle.write(",".join(self.names) + "\n")
        return self

    def write(self, columns: Mapping[str, np.ndarray]) -> None:
        """Append a block: ``columns`` maps every name to an ``(m,)`` array."""
        if self._handle is None:
            raise DataError(f"{self.path}: write() outside the writer's with block")
        missing = [name for name in self.names if name not in columns]
        if missing:
            raise DataError(f"{self.path}: block without column(s) {missing}")
        block = np.column_stack([np.asarray(columns[name], dtype=float) for name in self.names])
        for start in range(0, len(block), _ROWS_PER_FORMAT):
            part = block[start:start + _ROWS_PER_FORMAT]
            # One format operation per part: numpy.savetxt formats row by row.
            self._handle.write((self._format * len(part)) % tuple(part.ravel().tolist()))
        self.rows += len(block)

    def __exit__(self, kind: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self._handle = None
        self._stack.__exit__(kind, exc, tb)
        if kind is None:
            with atomic_write(sidecar_path(self.path), "w") as handle:
                handle.write(metadata_json(self.metadata))


__all__ = ["CsvTableWriter"]
