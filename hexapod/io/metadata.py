"""What a written table is: command line, package version, units, flag legend, ``extra``.

The data files stay plain tables that every standard reader opens with its
defaults (the header row first, no comment lines); what describes them goes
beside the data:

- a CSV ``poses.csv`` gets a JSON sidecar ``poses.csv.json``;
- an ``.npz`` archive carries the same JSON as a string entry named
  :data:`NPZ_METADATA_KEY` (``"__metadata__"``), which the table reader skips;
- a ``.parquet`` file carries it in its key-value metadata under
  :data:`PARQUET_METADATA_KEY` (``"hexapod-pose"``), and each field's unit in
  the field's own metadata.

The JSON object has these keys (all always present)::

    {
      "format": "hexapod-pose/results",      # what the table is (see each writer)
      "format_version": 2,
      "package": "hexapod-pose", "version": "0.1.0",
      "command": "hexapod estimate rec.csv --out poses.csv",   # or null
      "columns": {"t": {"unit": "s", "description": "sample time"}, ...},
      "flags": {"1": "ENCODER_REJECTED", ...},   # bit value -> meaning; {} if none
      "extra": {}                                # free mapping (e.g. the identified model)
    }

``extra`` is for the caller (plain JSON types); the other keys are the
writer's. Read it back with :func:`read_metadata`.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from estimation.errors import DataError

__all__ = [
    "FORMAT_VERSION",
    "NPZ_METADATA_KEY",
    "PARQUET_METADATA_KEY",
    "make_metadata",
    "metadata_json",
    "read_metadata",
    "sidecar_path",
]

FORMAT_VERSION = 2
NPZ_METADATA_KEY = "__metadata__"
PARQUET_METADATA_KEY = "hexapod-pose"
PACKAGE = "hexapod-pose"


def _version() -> str:
    from importlib import metadata

    try:
        return metadata.version(PACKAGE)
    except metadata.PackageNotFoundError:
        return "unknown"


def sidecar_path(path: str | os.PathLike[str]) -> Path:
    """The JSON sidecar of a CSV table: ``poses.csv`` -> ``poses.csv.json``."""
    path = Path(path)
    return path.with_name(path.name + ".json")


def make_metadata(
    kind: str,
    columns: Mapping[str, tuple[str, str]],
    *,
    command: str | None = None,
    flags: Mapping[int, str] | None = None,
    extra: Mapping[str, Any] | None = None,
) -> dict[str, Any]:
    """Build the metadata object of a table.

    Parameters
    ----------
    kind
        What the table is, e.g. ``"recording"``, ``"results"``, ``"strut"``.
    columns
        Column name -> ``(unit, description)``; ``""`` unit for dimensionless.
    command
        The command line that made the file, or ``None``.
    flags
        Bit value -> meaning of the table's ``flags`` column, if it has one.
    extra
        Free JSON-serialisable mapping (copied).

    Raises
    ------
    DataError
        ``extra`` is not JSON-serialisable (naming the offending type).
    """
    if not isinstance(columns, Mapping) or not all(
        isinstance(v, tuple) and len(v) == 2 for v in columns.values()
    ):
        raise DataError(f"columns: {columns!r:.80}; expected a mapping name -> (unit, description)")
    if extra is not None and not isinstance(extra, Mapping):
        raise DataError(f"extra: a {type(extra).__name__}; expected a mapping (JSON object)")
    data = {
        "format": f"{PACKAGE}/{kind}",
        "format_version": FORMAT_VERSION,
        "package": PACKAGE,
        "version": _version(),
        "command": command,
        "columns": {name: {"unit": unit, "description": text} for name, (unit, text) in columns.items()},
        "flags": {str(int(bit)): text for bit, text in (flags or {}).items()},
        "extra": dict(extra or {}),
    }
    metadata_json(data)
    return data


def json_safe(value: Any) -> Any:
    """``value`` with non-finite floats as the strings ``"nan"``, ``"inf"``, ``"-inf"``.

    JSON has no such numbers, yet an identification's "not identified"
    parameter has an infinite std: written as a string, it stays readable.
    Mappings become dicts, tuples lists, numpy scalars Python numbers.
    """
    if isinstance(value, Mapping):
        return {str(k): json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    if hasattr(value, "item") and callable(value.item) and not isinstance(value, str):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return "nan" if math.isnan(value) else ("inf" if value > 0 else "-inf")
    return value


def metadata_json(metadata: Mapping[str, Any]) -> str:
    """Serialise ``metadata`` as indented JSON; a DataError names a value JSON cannot hold."""
    try:
        return json.dumps(metadata, indent=2, allow_nan=False) + "\n"
    except (TypeError, ValueError) as exc:
        raise DataError(f"metadata: {exc}; expected plain JSON types (str, number, list, dict)") from None


def read_metadata(path: str | os.PathLike[str]) -> dict[str, Any] | None:
    """The metadata of a table written by this project, or ``None`` if it has none.

    Reads ``<path>.json`` beside a CSV, the ``__metadata__`` entry of an
    ``.npz``, or the ``hexapod-pose`` key-value metadata of a ``.parquet``.

    Raises
    ------
    DataError
        The sidecar or entry exists but is not a JSON object.
    """
    path = Path(path)
    if path.suffix.lower() == ".parquet":
        from hexapod.io.parquet_reader import parquet_metadata_text

        text = parquet_metadata_text(path, PARQUET_METADATA_KEY)
        if text is None:
            return None
        where = f"{path} key-value metadata {PARQUET_METADATA_KEY!r}"
    elif path.suffix.lower() == ".npz":
        import numpy as np

        try:
            with np.load(path, allow_pickle=False) as archive:
                if NPZ_METADATA_KEY not in archive.files:
                    return None
                text = str(archive[NPZ_METADATA_KEY])
        except Exception as exc:  # numpy raises OSError, ValueError, BadZipFile ...
            raise DataError(f"{path}: cannot read as .npz ({exc})") from None
        where = f"{path} entry {NPZ_METADATA_KEY!r}"
    else:
        side = sidecar_path(path)
        if not side.is_file():
            return None
        try:
            text = side.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise DataError(f"{side}: cannot read ({exc})") from None
        where = str(side)
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise DataError(f"{where}: not valid JSON ({exc})") from None
    if not isinstance(data, dict):
        raise DataError(f"{where}: a JSON {type(data).__name__}; expected an object")
    return data
