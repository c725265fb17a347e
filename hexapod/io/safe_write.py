"""Writing files safely: never onto an input, all or nothing, nothing left behind.

Every file the project writes goes through :func:`atomic_write`: the bytes go
to a hidden temporary file in the target's folder, which then replaces the
target with :func:`os.replace` (atomic on POSIX and Windows), so a reader
never sees a half-written file and a failure leaves any previous file
untouched. The temporary file is removed on any exception, and on SIGTERM or
SIGINT while the write runs: for its duration :func:`atomic_write` installs
handlers that turn those signals into exceptions (``SystemExit(143)`` and
``KeyboardInterrupt``), and restores the previous handlers afterwards.

:func:`check_output` is the check a command runs *before* its computation: the
target is not one of the command's inputs (compared by resolved path and
:func:`os.path.samefile`), is not a folder, and its folder exists and takes a
new file. Every failure is an :class:`OutputError`, which is both a
:class:`~hexapod.errors.HexapodError` and an :class:`OSError`.
"""

from __future__ import annotations

import contextlib
import os
import signal
import tempfile
import threading
from collections.abc import Iterable, Iterator
from pathlib import Path
from types import FrameType
from typing import IO, Any

from estimation.errors import HexapodError

__all__ = ["OutputError", "atomic_write", "check_output", "check_output_folder", "os_error_message"]

#: Exit status of a process ended by SIGTERM (128 + 15), as a shell reports it.
SIGTERM_STATUS = 128 + signal.SIGTERM


class OutputError(HexapodError, OSError):
    """An output file or folder cannot be written (bad target, an input, an OS error)."""


def os_error_message(exc: OSError) -> str:
    """One line for an :class:`OSError`: ``path: reason`` (no ``[Errno n]`` prefix)."""
    reason = exc.strerror or str(exc) or type(exc).__name__
    return f"{exc.filename}: {reason}" if exc.filename else reason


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


def _raise_terminated(signum: int, frame: FrameType | None) -> None:
    raise SystemExit(SIGTERM_STATUS)


def _raise_interrupt(signum: int, frame: FrameType | None) -> None:
    raise KeyboardInterrupt


@contextlib.contextmanager
def _signals_raise() -> Iterator[None]:
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {
        signal.SIGTERM: signal.signal(signal.SIGTERM, _raise_terminated),
        signal.SIGINT: signal.signal(signal.SIGINT, _raise_interrupt),
    }
    try:
        yield
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler if handler is not None else signal.SIG_DFL)


@contextlib.contextmanager
def atomic_write(
    path: str | os.PathLike[str], mode: str = "w", *, encoding: str | None = "utf-8"
) -> Iterator[IO[Any]]:
    """Open a temporary file that replaces ``path`` when the ``with`` block succeeds.

    Parameters
    ----------
    path
        Target file; its folder must exist.
    mode
        ``"w"`` (text, ``encoding``, ``\\n`` line ends) or ``"wb"`` (bytes).
    encoding
        Text encoding (ignored for ``"wb"``).

    Yields
    ------
    file object
        Write the whole content to it; do not close it.

    Raises
    ------
    OutputError
        The folder is missing or not writable, or the write or the replace
        fails (a full disk, a target that is a folder); the temporary file is
        removed first.
    """
    if mode not in ("w", "wb"):
        raise OutputError(f"mode: {mode!r}; expected 'w' (text) or 'wb' (bytes)")
    target = Path(path)
    folder = target.parent if str(target.parent) else Path(".")
    if not folder.is_dir():
        raise OutputError(f"{target}: folder {folder} does not exist; expected an existing folder")
    with _signals_raise():
        try:
            fd, tmp_name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=folder)
        except OSError as exc:
            raise OutputError(f"{target}: cannot write ({os_error_message(exc)})") from None
        try:
            # mkstemp makes the file private (0600); give it the usual permissions.
            umask = os.umask(0)
            os.umask(umask)
            os.chmod(tmp_name, 0o666 & ~umask)
            text = mode == "w"
            with os.fdopen(fd, mode, encoding=encoding if text else None,
                           newline="" if text else None) as handle:
                yield handle
            os.replace(tmp_name, target)
        except BaseException as exc:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(tmp_name)
            if isinstance(exc, OSError) and not isinstance(exc, HexapodError):
                raise OutputError(f"{target}: cannot write ({os_error_message(exc)})") from exc
            raise
