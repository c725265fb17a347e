"""``hexapod simulate``: a recording of the hexapod twin following a toolpath."""

from __future__ import annotations

import argparse
from pathlib import Path

from hexapod.cli import _files


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``hexapod simulate``."""
    parser = subparsers.add_parser(
        "simulate",
        help="simulate the default machine's sensors along a toolpath and write a recording",
        description="Run the digital twin (servo, ball screw, structural mode, encoder and "
        "accelerometer on each of the six struts) along a TCP toolpath and write the recording "
        "(t, enc1..6, acc1..6, temp1..6, ref_x..ref_qw) as CSV (metadata in <out>.json) or .npz.",
    )
    parser.add_argument("--toolpath", choices=_files.TOOLPATH_NAMES, default="circle",
                        help="TCP toolpath")
    parser.add_argument("--out", type=Path, required=True, help="recording to write (.csv/.npz)")
    parser.add_argument("--seed", type=_files.nonnegative_int, default=0,
                        help="seed of the sensor noise (0 <= seed < 2**32)")
    parser.add_argument("--feed-mm-s", type=_files.positive_float, default=100.0,
                        help="path speed [mm/s]")
    parser.add_argument("--radius-mm", type=_files.positive_float, default=20.0,
                        help="size of the toolpath (circle/helix radius, move length) [mm]")
    parser.add_argument("--dwell-s", type=float, default=0.5, help="rest before/after moves [s]")
    parser.add_argument("--accel-units", choices=("m/s2", "V"), default="m/s2",
                        help="unit of the accelerometer columns")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Simulate and write the recording; print a one-line summary."""
    _files.check_output_file(args.out)
    from estimation.errors import ConfigError
    from hexapod.io import write_recording
    from hexapod.model import Hexapod
    from hexapod.twin.hexapod_twin import HexapodTwinSpec, simulate_hexapod
    from hexapod.twin.toolpath import MotionLimits, make_toolpath

    if not 0.0 <= args.dwell_s < float("inf"):
        raise ConfigError(f"--dwell-s: {args.dwell_s!r}; expected a finite number >= 0 [s]")
    hexapod = Hexapod.default()
    spec = HexapodTwinSpec(limits=MotionLimits(feed=args.feed_mm_s * 1e-3),
                           accel_output=args.accel_units)
    g = hexapod.geometry
    dt = 1.0 / (spec.sample_rate_hz * spec.oversample)
    tcp = make_toolpath(args.toolpath, g.T_base_home * g.T_platform_tcp, limits=spec.limits,
                        dt=dt, radius=args.radius_mm * 1e-3, dwell=args.dwell_s)
    twin = simulate_hexapod(hexapod, tcp, spec, seed=args.seed)
    rec = twin.recording
    path = write_recording(args.out, rec, command=_files.command_line(args),
                           accel_unit=args.accel_units)
    print(f"wrote {path}: {len(rec)} samples over {rec.t[-1] - rec.t[0]:.3f} s "
          f"({args.toolpath}, seed {args.seed})")
    return 0
