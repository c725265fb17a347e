"""What every sub-command does with files: check outputs first, read and convert inputs at the edge.

This module is imported when the parser is built, so at module level it
imports only the standard library (``hexapod --help`` must stay fast); the
numerical stack is imported inside the functions that need it.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Iterable
from pathlib import Path

__all__ = [
    "RECORDING_SUFFIXES",
    "TOOLPATH_NAMES",
    "add_unit_options",
    "check_model_output",
    "check_output_file",
    "check_output_folder",
    "command_line",
    "nonnegative_int",
    "note",
    "positive_float",
]

#: The twin's toolpaths (``hexapod.twin.toolpath.TOOLPATHS``, which a test holds equal),
#: spelt out here so that building the parser does not import the twin.
TOOLPATH_NAMES: tuple[str, ...] = ("circle", "helix", "moves", "sweep")
#: The edge rules' units of a recording (``hexapod.edge_rules.RECORDING_LENGTH_UNITS`` and
#: ``TIME_UNITS``, which a test holds equal), spelt out for the same reason.
LENGTH_UNITS: tuple[str, ...] = ("m", "mm", "um")
TIME_UNITS: tuple[str, ...] = ("s", "ms", "us")
#: The suffixes of a recording (``hexapod.io.RECORDING_SUFFIXES``, which a test holds equal).
RECORDING_SUFFIXES: tuple[str, ...] = (".csv", ".npz", ".parquet", ".tdms", ".mf4", ".mdf", ".h5",
                                       ".hdf5")


def nonnegative_int(text: str) -> int:
    """argparse type: an integer >= 0 (a seed)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if value < 0 or value >= 2**32:
        raise argparse.ArgumentTypeError(f"{value} out of range; expected 0 <= value < 2**32")
    return value


def positive_float(text: str) -> float:
    """argparse type: a finite float > 0."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not 0 < value < float("inf"):
        raise argparse.ArgumentTypeError(f"{value!r}; expected a finite number > 0")
    return value


def add_unit_options(parser: argparse.ArgumentParser, *, lengths: bool = True) -> None:
    """Add ``--time-units`` (and ``--length-units``): the recording's units, converted on reading."""
    parser.add_argument("--time-units", choices=TIME_UNITS, default="s",
                        help="unit of the recording's t column (converted to s on reading)")
    if lengths:
        parser.add_argument("--length-units", choices=LENGTH_UNITS, default="m",
                            help="unit of the recording's encoder columns (converted to m)")


def command_line(args: argparse.Namespace) -> str | None:
    """The command line that ran, for the metadata of the files it writes."""
    return getattr(args, "command_line", None)


def note(message: str) -> None:
    """Print one ``note:`` line on stderr (what was accepted but should be known)."""
    print(f"note: {message}", file=sys.stderr)


def _sidecar(path: Path) -> Path | None:
    from hexapod.io.metadata import sidecar_path

    return sidecar_path(path) if path.suffix.lower() == ".csv" else None


def check_output_file(
    path: Path,
    *,
    inputs: Iterable[os.PathLike[str] | str | None] = (),
    option: str = "--out",
    suffixes: tuple[str, ...] | None = (".csv", ".npz", ".parquet"),
    companions: Iterable[Path] = (),
) -> Path:
    """Check before computing that ``path`` (its JSON sidecar and ``companions``) may be written.

    Raises
    ------
    OutputError
        As :func:`hexapod.io.safe_write.check_output`, for the file or a companion.
    """
    from hexapod.io.safe_write import check_output

    inputs = [source for source in inputs if source is not None]
    target = check_output(path, inputs=inputs, option=option, suffixes=suffixes)
    extra = [*companions]
    side = _sidecar(target) if suffixes is not None and ".csv" in suffixes else None
    if side is not None:
        extra.append(side)
    for companion in extra:
        check_output(companion, inputs=inputs, option=f"{option} (writes {companion.name})")
    return target


def check_model_output(out: Path, *, config: Path | None,
                       inputs: Iterable[os.PathLike[str] | str | None] = ()) -> bool:
    """Check the model file ``--out`` before computing; True when it is ``--config`` itself.

    A machine's model file grows in place through commissioning (``identify``,
    ``compensate``, ``calibrate`` add what they learn and keep the rest): ``--out``
    may name the ``--config`` it extends (its previous text is kept as ``<out>.bak``),
    never another input.
    """
    in_place = config is not None and Path(out).resolve() == Path(config).resolve()
    check_output_file(out, inputs=[*inputs, None if in_place else config], suffixes=(".toml",))
    if in_place:
        from hexapod.model_file import backup_path

        note(f"{out}: updated in place (the previous file kept as {backup_path(out).name})")
    return in_place


def check_output_folder(
    path: Path, *, inputs: Iterable[os.PathLike[str] | str | None] = (), option: str = "--out"
) -> Path:
    """Check before computing that ``path`` is or can be made a writable folder, not an input."""
    from hexapod.io.safe_write import check_output_folder as check

    return check(path, inputs=[source for source in inputs if source is not None], option=option)
