"""Writing a file all or nothing: a temporary file in the target's folder, then a rename.

The bytes go to a hidden temporary file in the target's folder, which then
replaces the target with :func:`os.replace` (atomic on POSIX and Windows), so
a reader never sees a half-written file and a failure leaves any previous
file untouched. The temporary file is removed on any exception, and on
SIGTERM or SIGINT while the write runs: for its duration :func:`atomic_write`
installs handlers that turn those signals into exceptions
(``SystemExit(143)`` and ``KeyboardInterrupt``), and restores the previous
handlers afterwards.

Every package writes through it (:mod:`hexapod.io.safe_write` re-exports it
with the checks a command runs before writing), so it lives at the bottom.
"""

from __future__ import annotations

import contextlib
import os
import signal
import tempfile
import threading
from collections.abc import Iterator
from pathlib import Path
from types import FrameType
from typing import IO, Any

from estimation.errors import HexapodError

__all__ = ["OutputError", "atomic_write", "os_error_message", "save_figure"]

#: Exit status of a process ended by SIGTERM (128 + 15), as a shell reports it.
SIGTERM_STATUS = 128 + signal.SIGTERM


class OutputError(HexapodError, OSError):
    """An output file or folder cannot be written (bad target, an input, an OS error)."""


def os_error_message(exc: OSError) -> str:
    """One line for an :class:`OSError`: ``path: reason`` (no ``[Errno n]`` prefix)."""
    reason = exc.strerror or str(exc) or type(exc).__name__
    return f"{exc.filename}: {reason}" if exc.filename else reason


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


def save_figure(figure: Any, path: str | os.PathLike[str], **options: Any) -> Path:
    """``figure.savefig(path, **options)`` written through :func:`atomic_write`; return the path.

    The format is the suffix's, as :meth:`matplotlib.figure.Figure.savefig`
    infers it from a file name (no suffix: matplotlib's default format, its
    suffix appended). Raises :class:`OutputError` as :func:`atomic_write`.
    """
    target = Path(path)
    form = target.suffix[1:].lower()
    if not form:
        from matplotlib import rcParams

        form = str(rcParams["savefig.format"])
        target = target.with_name(f"{target.name}.{form}")
    with atomic_write(target, "wb") as handle:
        figure.savefig(handle, format=form, **options)
    return target
