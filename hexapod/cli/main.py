"""Entry point of the ``hexapod`` command.

Each sub-command lives in its own module of this package and exposes
``add_parser(subparsers)``, which registers the parser and sets
``func(args) -> int`` as its default. Errors of the project's own types end
the program with a one-line message and exit status 2, never a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from hexapod.errors import HexapodError

#: Sub-command modules, in the order ``hexapod --help`` lists them.
COMMANDS: tuple[str, ...] = (
    "hexapod.cli.urdf_command",
    "hexapod.cli.demo_command",
    "hexapod.cli.simulate_command",
    "hexapod.cli.estimate_command",
    "hexapod.cli.view_command",
    "hexapod.cli.strut_command",
    "hexapod.cli.budget_command",
    "hexapod.cli.calibrate_command",
)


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


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line ``argv`` (default ``sys.argv[1:]``); return the exit status."""
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except HexapodError as exc:
        print(f"hexapod {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"hexapod {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    raise SystemExit(main())
