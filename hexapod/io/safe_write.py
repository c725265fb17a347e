"""Writing files safely: never onto an input, all or nothing, nothing left behind.

Every file the project writes goes through :func:`atomic_write`: the bytes go
to a hidden temporary file in the target's folder, which then replaces the
target with :func:`os.replace`, so a reader never sees a half-written file
and a failure (or SIGTERM, SIGINT) leaves any previous file untouched and no
temporary file behind. The writer itself is
:func:`estimation._infra.atomic.atomic_write`, at the bottom of the packages
so that all of them can use it; it is re-exported here.

:func:`check_output` is the check a command runs *before* its computation: the
target is not one of the command's inputs (compared by resolved path and
:func:`os.path.samefile`), is not a folder, and its folder exists and takes a
new file. Every failure is an :class:`OutputError`, which is both a
:class:`~hexapod.errors.HexapodError` and an :class:`OSError`.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterable
from pathlib import Path

from estimation._infra.atomic import OutputError, atomic_write, os_error_message, save_figure

__all__ = ["OutputError", "atomic_write", "check_output", "check_output_folder", "os_error_message",
           "save_figure"]


def _same(a: Path, b: Path) -> bool:
    try:
        if a.resolve() == b.resolve():
            return True
        return a.exists() and b.exists() and os.path.samefile(a, b)
    except OSError:
        return False


def _folder_takes_files(folder: Path, target: Path) -> None:
    if not folder.exists():
        raise OutputError(f"{target}: folder {folder} does not exist; expected an existing folder")
    if not folder.is_dir():
        raise OutputError(f"{target}: {folder} is not a folder")
    try:
        # The real test (os.access is wrong for root and for read-only mounts).
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError as exc:
        raise OutputError(
            f"{target}: cannot create a file in {folder} ({exc.strerror or exc}); "
            f"expected a writable folder"
        ) from None


def check_output(
    path: str | os.PathLike[str],
    *,
    inputs: Iterable[str | os.PathLike[str] | None] = (),
    option: str = "--out",
    suffixes: tuple[str, ...] | None = None,
) -> Path:
    """Check, before any computation, that ``path`` can be written as a new file.

    Parameters
    ----------
    path
        The file a command will write.
    inputs
        The files the command reads (``None`` entries are skipped); ``path``
        must be none of them.
    option
        The option that named ``path``, for the message (``"--out"``).
    suffixes
        Accepted suffixes (lower case, with the dot), or ``None`` for any.

    Returns
    -------
    pathlib.Path
        ``path`` as a :class:`~pathlib.Path`.

    Raises
    ------
    OutputError
        ``path`` is one of ``inputs``, an existing folder, has a suffix not in
        ``suffixes``, or its folder is missing, not a folder or not writable.
    """
    target = Path(path)
    if target.is_dir():
        raise OutputError(f"{option} {target}: is a folder; expected a file name")
    for source in inputs:
        if source is not None and _same(target, Path(source)):
            raise OutputError(
                f"{option} {target}: is an input of this command ({source}); "
                f"expected a different file, the input is left unchanged"
            )
    if suffixes is not None and target.suffix.lower() not in suffixes:
        raise OutputError(
            f"{option} {target}: suffix {target.suffix or '(none)'!r}; expected one of {suffixes}"
        )
    _folder_takes_files(target.parent if str(target.parent) else Path("."), target)
    return target


def check_output_folder(
    path: str | os.PathLike[str],
    *,
    inputs: Iterable[str | os.PathLike[str] | None] = (),
    option: str = "--out",
) -> Path:
    """Check that ``path`` is, or can be made, a writable folder that is not an input.

    The folder itself may be missing (the command creates it); its nearest
    existing ancestor must then be a writable folder.

    Raises
    ------
    OutputError
        ``path`` is an existing file (or one of ``inputs``), or no file can be
        created where it would be.
    """
    target = Path(path)
    for source in inputs:
        if source is not None and _same(target, Path(source)):
            raise OutputError(f"{option} {target}: is an input of this command ({source})")
    if target.exists() and not target.is_dir():
        raise OutputError(f"{option} {target}: is a file; expected a folder")
    existing = target
    while not existing.exists():
        existing = existing.parent
    if not existing.is_dir():
        raise OutputError(f"{option} {target}: {existing} is a file; expected a folder")
    _folder_takes_files(existing, target)
    return target
