"""``hexapod urdf``: regenerate a URDF and its closure sidecar from a geometry."""

from __future__ import annotations

import argparse
from pathlib import Path

from hexapod.cli import _files


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``hexapod urdf``."""
    parser = subparsers.add_parser(
        "urdf",
        help="write the URDF (+ .closures.toml) of a hexapod geometry",
        description="Generate the URDF of the default machine (or of a config's [geometry]) "
        "and its closure sidecar. The shipped urdf/hexapod.urdf is made with this command.",
    )
    parser.add_argument("--out", type=Path, default=Path("urdf/hexapod.urdf"),
                        help="URDF path to write (.urdf)")
    parser.add_argument("--config", type=Path, default=None,
                        help="TOML file whose [geometry] table describes the machine (default: built-in)")
    parser.add_argument("--name", default="hexapod", help="robot name in the URDF")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Write the files and print their paths."""
    from hexapod.urdf_writer import closures_path

    # A URDF over a recording or a config is a typo, not a wish: demand the suffix.
    _files.check_output_file(args.out, inputs=(args.config,), suffixes=(".urdf",),
                             companions=(closures_path(args.out),))
    from hexapod.geometry import HexapodGeometry
    from hexapod.urdf_writer import write_urdf

    geometry = HexapodGeometry.default()
    if args.config is not None:
        from hexapod.config import load_config

        geometry = load_config(args.config).geometry
    urdf, sidecar = write_urdf(geometry, args.out, name=args.name)
    print(f"wrote {urdf} and {sidecar}")
    return 0
