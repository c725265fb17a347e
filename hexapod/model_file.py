"""Write the machine model file: one TOML file that grows through commissioning.

:func:`hexapod.config.load_config` reads the file; this module writes it.
Identification writes ``[estimator]`` (the struts' models) and
``[identification]``; calibration ``[geometry]`` and ``[calibration]``;
encoder compensation ``[compensation]``. A writer given the file the
machine was described by so far (``base``) keeps every section it does not
replace, so each commissioning step adds to the same file.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import tomli_w

from estimation.errors import ConfigError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib


def _plain(value: Any) -> Any:
    """``value`` with mappings as dicts and tuples as lists (what ``tomli_w`` writes)."""
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (tuple, list)):
        return [_plain(v) for v in value]
    if hasattr(value, "item") and callable(value.item):  # numpy scalars
        return value.item()
    return value


def model_file_text(tables: Mapping[str, Mapping[str, Any]], *,
                    base: str | os.PathLike[str] | None = None, header: str = "") -> str:
    """The text of a model file with ``tables`` (section name -> table) over ``base``'s sections."""
    data: dict[str, Any] = {}
    if base is not None:
        try:
            data = tomllib.loads(Path(base).read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
            raise ConfigError(f"{base}: cannot read the model file to extend ({exc})") from exc
    data.update(_plain(tables))
    lines = [f"# {line}" if line else "#" for line in header.splitlines()]
    return ("\n".join(lines) + "\n\n" if lines else "") + tomli_w.dumps(data)


def write_model_file(path: str | os.PathLike[str], tables: Mapping[str, Mapping[str, Any]], *,
                     base: str | os.PathLike[str] | None = None, header: str = "") -> Path:
    """Write ``tables`` (over ``base``'s other sections) to ``path`` atomically; return it.

    Written by :func:`hexapod.io.safe_write.atomic_write`: a reader never sees
    half a file, and an error or a signal leaves no temporary file. A file that
    grows in place (``path`` is ``base``: commissioning adds what it learnt to
    the machine's file) keeps its previous text in :func:`backup_path`.
    """
    from hexapod.io.safe_write import atomic_write

    path = Path(path)
    text = model_file_text(tables, base=base, header=header)
    if base is not None and path.exists() and path.resolve() == Path(base).resolve():
        previous = path.read_bytes()
        with atomic_write(backup_path(path), "wb") as stream:
            stream.write(previous)
    with atomic_write(path, "w") as stream:
        stream.write(text)
    return path


def backup_path(path: str | os.PathLike[str]) -> Path:
    """Where a model file updated in place keeps its previous version: ``<path>.bak``."""
    path = Path(path)
    return path.with_name(path.name + ".bak")


__all__ = ["backup_path", "model_file_text", "write_model_file"]
