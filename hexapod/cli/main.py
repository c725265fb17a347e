"""Entry point of the ``hexapod`` command.

Each sub-command lives in its own module of this package and exposes
``add_parser(subparsers)``, which registers the parser and sets
``func(args) -> int`` as its default. A sub-command module imports only the
standard library at module level and its heavy modules (numpy, pinocchio,
casadi, scipy, matplotlib, meshcat, the pipeline) inside ``run``, so that
``hexapod --help`` and ``hexapod SUB --help`` start fast; adding a command is
one line in :data:`COMMANDS`.

The error contract (exit status, one line on stderr, never a traceback for
bad input):

====================================  ======  ==========================================
what                                  status  stderr
====================================  ======  ==========================================
success                               0
bad option (argparse)                 2       usage line and ``hexapod SUB: error: ...``
bad input, config or output           2       ``hexapod SUB: error: <message>``
(a :class:`~hexapod.errors.HexapodError`)
any other OS error (disk full ...)    2       ``hexapod SUB: error: <path>: <reason>``
stdout closed early (``| head``)      141     nothing (128 + SIGPIPE, as a shell reports)
Ctrl-C (SIGINT)                       130     ``hexapod SUB: interrupted``
SIGTERM while writing a file          143     nothing; the temporary file is removed
====================================  ======  ==========================================
"""

from __future__ import annotations

import argparse
import importlib
import os
import shlex
import sys
from collections.abc import Sequence

from hexapod.errors import HexapodError

#: Sub-command modules, in the order ``hexapod --help`` lists them.
COMMANDS: tuple[str, ...] = (
    "hexapod.cli.urdf_command",
    "hexapod.cli.demo_command",
    "hexapod.cli.simulate_command",
    "hexapod.cli.estimate_command",
    "hexapod.cli.identify_command",
    "hexapod.cli.compensate_command",
    "hexapod.cli.view_command",
    "hexapod.cli.strut_command",
    "hexapod.cli.budget_command",
    "hexapod.cli.calibrate_command",
)

#: Exit statuses of the error contract (see the module docstring).
EXIT_ERROR = 2
EXIT_BROKEN_PIPE = 128 + 13
EXIT_INTERRUPTED = 130


def build_parser() -> argparse.ArgumentParser:
    """Return the argument parser with every sub-command registered."""
    parser = argparse.ArgumentParser(
        prog="hexapod",
        description="Hexapod TCP pose estimation from fused strut encoders and accelerometers.",
    )
    subparsers = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in COMMANDS:
        importlib.import_module(name).add_parser(subparsers)
    return parser


def _one_line(text: str) -> str:
    return "; ".join(line.strip() for line in str(text).splitlines() if line.strip())


def _silence_stdout() -> None:
    # After a broken pipe, the interpreter's final flush of stdout would fail
    # again and print a traceback; point the descriptor at /dev/null instead.
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError, AttributeError):
        pass


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line ``argv`` (default ``sys.argv[1:]``); return the exit status."""
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as exc:  # --help (0) or a usage error (2), already printed
        return exc.code if isinstance(exc.code, int) else EXIT_ERROR
    args.command_line = shlex.join(["hexapod", *argv])
    name = f"hexapod {args.command}"
    try:
        status = int(args.func(args) or 0)
        sys.stdout.flush()
        return status
    except BrokenPipeError:
        _silence_stdout()
        return EXIT_BROKEN_PIPE
    except HexapodError as exc:
        print(f"{name}: error: {_one_line(str(exc))}", file=sys.stderr)
        return EXIT_ERROR
    except OSError as exc:
        from hexapod.io.safe_write import os_error_message

        print(f"{name}: error: {_one_line(os_error_message(exc))}", file=sys.stderr)
        return EXIT_ERROR
    except KeyboardInterrupt:
        print(f"{name}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


if __name__ == "__main__":
    raise SystemExit(main())
