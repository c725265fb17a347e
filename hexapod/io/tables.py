"""Column tables on disk: CSV with a header row, or ``.npz`` or ``.parquet`` with the same names.

Every file the project reads or writes (recordings, results) is a table of
named float columns of equal length.

Reading is tolerant of how files really come: a UTF-8 byte-order mark, quoted
column names, ``,`` ``;`` or tab as the delimiter (detected from the header
row), Windows line ends, and leading ``#`` comment lines (files of older
versions). Every cell is checked; a bad one is a
:class:`~hexapod.errors.DataError` naming the file, the 1-based data row and
the column.

Writing (:func:`write_table_atomic`) puts the header row first and no comment
lines, so ``csv.DictReader``, ``numpy.genfromtxt(names=True, delimiter=",")``,
``numpy.loadtxt(skiprows=1)``, pandas and spreadsheets read it with their
defaults; what describes the table (units, command line, version, flags) goes
to a JSON sidecar ``<file>.json`` (see :mod:`hexapod.io.metadata`), or into the
``.npz`` or ``.parquet`` itself (Parquet needs pyarrow, the ``parquet`` extra).
Writes are atomic (:func:`hexapod.io.safe_write.atomic_write`).
"""

from __future__ import annotations

import csv
import os
import warnings
from collections.abc import Mapping
from pathlib import Path
from typing import IO, Any

import numpy as np

from estimation.errors import DataError
from hexapod.io.metadata import NPZ_METADATA_KEY, make_metadata, metadata_json, sidecar_path
from hexapod.io.safe_write import atomic_write

__all__ = ["DELIMITERS", "SUFFIXES", "read_table", "write_table_atomic"]

#: File suffixes :func:`read_table` and :func:`write_table_atomic` understand.
SUFFIXES: tuple[str, ...] = (".csv", ".npz", ".parquet")
#: Delimiters a CSV may use, detected from its header row.
DELIMITERS: tuple[str, ...] = (",", ";", "\t")
_DELIMITER_NAMES = {",": "comma", ";": "semicolon", "\t": "tab"}


def _suffix(path: Path) -> str:
    suffix = path.suffix.lower()
    if suffix not in SUFFIXES:
        raise DataError(f"{path}: unknown table format {suffix or '(no suffix)'!r}; "
                        f"expected one of {SUFFIXES}")
    return suffix


def _header(handle: IO[str], path: Path) -> tuple[list[str], str, int]:
    """Skip blank and ``#`` lines; return the column names, the delimiter, the line number."""
    number = 0
    for line in handle:
        number += 1
        if line.strip() and not line.lstrip().startswith("#"):
            break
    else:
        raise DataError(f"{path}: empty file; expected a header row of column names")
    counts = {d: line.count(d) for d in DELIMITERS}
    delimiter = max(DELIMITERS, key=lambda d: counts[d]) if any(counts.values()) else ","
    names = [name.strip() for name in next(csv.reader([line], delimiter=delimiter))]
    if any(not name for name in names):
        raise DataError(f"{path}: header has an empty column name: {names} "
                        f"({_DELIMITER_NAMES[delimiter]}-delimited)")
    duplicates = sorted({name for name in names if names.count(name) > 1})
    if duplicates:
        raise DataError(f"{path}: duplicated column name(s) {duplicates} in the header")
    numeric = 0
    for name in names:
        try:
            float(name)
            numeric += 1
        except ValueError:
            pass
    if numeric == len(names):
        raise DataError(f"{path}: line {number} {line.strip()[:60]!r} is numbers; expected a "
                        f"header row of column names first")
    return names, delimiter, number


def _open_text(path: Path) -> IO[str]:
    try:
        # utf-8-sig drops a byte-order mark (Excel's "CSV UTF-8").
        return path.open(encoding="utf-8-sig", newline="")
    except OSError as exc:
        raise DataError(f"{path}: cannot open ({exc.strerror or exc})") from None


def _read_csv(path: Path) -> dict[str, np.ndarray]:
    # Fast path for well-formed files (an hour at 1 kHz is 3.6 M rows); the
    # cell-by-cell reader below runs only to name the bad cell on failure.
    try:
        with _open_text(path) as handle:
            names, delimiter, _ = _header(handle, path)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                table = np.loadtxt(handle, delimiter=delimiter, comments="#", ndmin=2,
                                   quotechar='"', dtype=float)
            if table.size == 0:
                table = table.reshape(0, len(names))
            if table.shape[1] == len(names):
                return {name: table[:, j].copy() for j, name in enumerate(names)}
    except UnicodeDecodeError as exc:
        raise DataError(f"{path}: byte {exc.start} ({exc.object[exc.start:exc.start + 1]!r}) is "
                        f"not UTF-8 text; expected a UTF-8 (or ASCII) CSV file") from None
    except ValueError:
        pass
    return _read_csv_checked(path)


def _cell(text: str, name: str, row: int, path: Path, delimiter: str) -> float:
    try:
        return float(text)
    except ValueError:
        pass
    hint = ""
    if "," in text and delimiter != ",":
        hint = " (a decimal comma? write numbers with a '.' decimal point)"
    raise DataError(f"{path}: row {row}, column {name!r}: cannot read {text.strip()!r} as a "
                    f"number{hint}")


def _read_csv_checked(path: Path) -> dict[str, np.ndarray]:
    with _open_text(path) as handle:
        names, delimiter, _ = _header(handle, path)
        rows = (line for line in handle if not line.lstrip().startswith("#"))
        values: list[list[float]] = []
        row_number = 0
        for cells in csv.reader(rows, delimiter=delimiter):
            if not cells or all(not cell.strip() for cell in cells):
                continue
            row_number += 1
            if len(cells) != len(names):
                found = [d for d in DELIMITERS if d != delimiter and any(d in c for c in cells)]
                hint = (f"; the row contains {_DELIMITER_NAMES[found[0]]}s but the header is "
                        f"{_DELIMITER_NAMES[delimiter]}-delimited" if found else "")
                raise DataError(f"{path}: row {row_number}: {len(cells)} cells; expected "
                                f"{len(names)} (one per header column){hint}")
            values.append([_cell(cell, name, row_number, path, delimiter)
                           for name, cell in zip(names, cells, strict=True)])
    table = np.asarray(values, dtype=float).reshape(len(values), len(names))
    return {name: table[:, j].copy() for j, name in enumerate(names)}


def _read_npz(path: Path) -> dict[str, np.ndarray]:
    try:
        archive = np.load(path, allow_pickle=False)
    except Exception as exc:  # numpy raises OSError, ValueError, zipfile.BadZipFile, EOFError
        raise DataError(f"{path}: cannot read as .npz ({type(exc).__name__}: {exc})") from None
    if not isinstance(archive, np.lib.npyio.NpzFile):
        raise DataError(f"{path}: a single .npy array, not an .npz archive of named columns")
    with archive:
        columns: dict[str, np.ndarray] = {}
        for name in archive.files:
            if name == NPZ_METADATA_KEY:
                continue
            try:
                column = np.asarray(archive[name])
            except Exception as exc:  # object arrays: ValueError with allow_pickle=False
                raise DataError(f"{path}: column {name!r} cannot be read without pickle ({exc}); "
                                f"expected a numeric array") from None
            if column.ndim != 1:
                raise DataError(f"{path}: column {name!r} has shape {column.shape}; expected 1-D (N,)")
            if column.dtype.kind not in "biuf":
                raise DataError(f"{path}: column {name!r} has dtype {column.dtype}; expected numbers")
            columns[name] = column.astype(float)
    lengths = {len(column) for column in columns.values()}
    if len(lengths) > 1:
        sizes = {name: len(column) for name, column in columns.items()}
        raise DataError(f"{path}: columns differ in length {sizes}; expected equal lengths")
    return columns


def read_table(path: str | os.PathLike[str]) -> dict[str, np.ndarray]:
    """Read a table of named float columns.

    Parameters
    ----------
    path
        A ``.csv`` file (one header row of names, then one row of numbers per
        sample; ``,`` ``;`` or tab delimited; a UTF-8 BOM, quoted names and
        ``#`` comment lines are accepted), an ``.npz`` archive of 1-D arrays
        with the same names, or a ``.parquet`` file of numeric columns.

    Returns
    -------
    dict[str, numpy.ndarray]
        Column name -> ``(N,)`` float array, in file order. Values are not
        checked for finiteness here: NaN handling belongs to the reader of
        the specific format (e.g. :func:`hexapod.io.read_recording`).

    Raises
    ------
    DataError
        Missing or unreadable file, a folder, unknown suffix, not UTF-8, no
        header row, a cell that is not a number (naming the 1-based data row
        and the column), ragged rows or columns, non-numeric ``.npz`` arrays.
    """
    if not isinstance(path, (str, os.PathLike)):
        raise DataError(f"path: {path!r} ({type(path).__name__}); expected a file path")
    path = Path(path)
    suffix = _suffix(path)
    if path.is_dir():
        raise DataError(f"{path}: is a folder; expected a {suffix} file")
    if not path.is_file():
        raise DataError(f"{path}: no such file")
    if suffix == ".parquet":
        from hexapod.io.parquet_reader import read_parquet_table

        return read_parquet_table(path)
    return _read_csv(path) if suffix == ".csv" else _read_npz(path)


def _validated_columns(columns: Mapping[str, Any], path: Path) -> dict[str, np.ndarray]:
    if not isinstance(columns, Mapping):
        raise DataError(f"{path}: columns is a {type(columns).__name__}; expected a mapping "
                        f"name -> (N,) array")
    arrays: dict[str, np.ndarray] = {}
    for name, value in columns.items():
        try:
            arrays[str(name)] = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            raise DataError(f"{path}: column {name!r} is not numeric") from None
    if not arrays:
        raise DataError(f"{path}: no columns to write")
    for name, array in arrays.items():
        if array.ndim != 1:
            raise DataError(f"{path}: column {name!r} has shape {array.shape}; expected (N,)")
        if any(c in name for c in ',;\t"\n') or not name.strip() or name == NPZ_METADATA_KEY:
            raise DataError(f"{path}: column name {name!r} is empty, reserved or contains a "
                            f"delimiter or quote")
    lengths = {len(array) for array in arrays.values()}
    if len(lengths) > 1:
        sizes = {name: len(array) for name, array in arrays.items()}
        raise DataError(f"{path}: columns differ in length {sizes}; expected equal lengths")
    return arrays


def write_table_atomic(
    path: str | os.PathLike[str],
    columns: Mapping[str, np.ndarray],
    *,
    metadata: Mapping[str, Any] | None = None,
) -> Path:
    """Write a table of named float columns, all or nothing, with its metadata.

    Parameters
    ----------
    path
        Target ``.csv``, ``.npz`` or ``.parquet`` file; its folder must exist.
    columns
        Column name -> ``(N,)`` array, all the same length; order is kept.
    metadata
        From :func:`hexapod.io.metadata.make_metadata`; ``None`` writes a
        minimal one (column names, no units). A CSV's goes to the sidecar
        ``<path>.json``, an ``.npz``'s into its ``__metadata__`` entry, a
        ``.parquet``'s into its key-value metadata (one row group).

    Returns
    -------
    pathlib.Path
        The written path.

    Raises
    ------
    DataError
        Bad columns or metadata.
    OutputError
        The file cannot be written (see :func:`hexapod.io.safe_write.atomic_write`).

    Notes
    -----
    A CSV starts with its header row (no comment lines); floats are written
    with 17 significant digits, so a round trip is exact.
    """
    path = Path(path)
    suffix = _suffix(path)
    arrays = _validated_columns(columns, path)
    if metadata is None:
        metadata = make_metadata("table", {name: ("", "") for name in arrays})
    text = metadata_json(metadata)
    if suffix == ".csv":
        with atomic_write(path, "w") as handle:
            handle.write(",".join(arrays) + "\n")
            np.savetxt(handle, np.column_stack(list(arrays.values())), delimiter=",", fmt="%.17g")
        with atomic_write(sidecar_path(path), "w") as handle:
            handle.write(text)
    elif suffix == ".parquet":
        from hexapod.io.parquet_writer import ParquetTableWriter

        with ParquetTableWriter(path, list(arrays), metadata) as writer:
            writer.write(arrays)
    else:
        with atomic_write(path, "wb") as handle:
            np.savez(handle, **arrays, **{NPZ_METADATA_KEY: np.array(text)})
    return path
