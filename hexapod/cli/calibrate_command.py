"""``hexapod calibrate``: identify the machine's geometry from a reference file, write the machine file."""

from __future__ import annotations

import argparse
from pathlib import Path

from hexapod.cli import _files


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``hexapod calibrate``."""
    parser = subparsers.add_parser(
        "calibrate",
        help="calibrate the geometry from reference poses (laser tracker) and encoder lengths",
        description="Read REFERENCE (columns enc1..enc6, ref_x, ref_y, ref_z [, ref_qx..ref_qw]; m), "
        "identify anchors, strut length offsets and the TCP offset, and write the calibrated "
        "[geometry] and a [calibration] report to --out.",
    )
    parser.add_argument("reference", type=Path, help="reference file (.csv or .npz)")
    parser.add_argument("--out", type=Path, required=True, help="machine TOML file to write")
    parser.add_argument("--config", type=Path, default=None,
                        help="TOML file whose [geometry] is the nominal machine (default: built-in)")
    parser.add_argument("--positions-only", action="store_true",
                        help="ignore orientation columns (a tracker without a 6-DoF probe)")
    parser.add_argument("--urdf", type=Path, default=None, help="also write the calibrated URDF here")
    parser.add_argument("--instrument", default="laser tracker", help="instrument name for the report")
    parser.add_argument("--position-std-um", type=float, default=5.0,
                        help="instrument position std per axis [um] (default 5)")
    parser.add_argument("--orientation-std-urad", type=float, default=20.0,
                        help="instrument orientation std per axis [urad] (default 20)")
    parser.add_argument("--encoder-std-um", type=float, default=0.5, help="encoder std [um] (default 0.5)")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Calibrate, write the files and print a short table."""
    _files.check_model_output(args.out, config=args.config, inputs=(args.reference,))
    if args.urdf is not None:
        _files.check_output_file(args.urdf, inputs=(args.reference, args.config, args.out),
                                 option="--urdf", suffixes=(".urdf",))
    import numpy as np

    from hexapod.calibration import (
        InstrumentNoise,
        calibrate_machine,
        calibrated_geometry,
        calibration_to_dict,
        read_reference,
        write_machine_file,
    )
    from hexapod.geometry import HexapodGeometry

    geometry = HexapodGeometry.default()
    if args.config is not None:
        from hexapod.config import load_config

        geometry = load_config(args.config).geometry
    instrument = InstrumentNoise(args.instrument, 1e-6 * args.position_std_um,
                                 1e-6 * args.orientation_std_urad, 1e-6 * args.encoder_std_um)
    data = read_reference(args.reference, geometry, positions_only=args.positions_only)
    result = calibrate_machine(geometry, data, instrument)
    calibrated = calibrated_geometry(geometry, result.parameters)
    write_machine_file(args.out, calibrated, calibration_to_dict(result, instrument, str(args.reference)),
                       base=args.config)
    print(f"calibrated from {result.n_poses} poses ({'positions' if data.positions_only else 'poses'}, "
          f"{result.residual.upper()} residual): TCP residual RMS {1e6 * result.position_rms_m:.2f} um, "
          f"chi2/dof {result.chi2_per_dof:.2f}, O1 {result.report.observability:.3g}")
    g, s = result.correction, result.std
    print(f"{'group':<18}{'max |change| [um]':>20}{'max std [um]':>15}")
    for name, sl in (("length offsets", slice(0, 6)), ("base anchors", slice(6, 24)),
                     ("platform anchors", slice(24, 42)), ("TCP translation", slice(42, 45))):
        print(f"{name:<18}{1e6 * np.max(np.abs(g[sl])):>20.2f}{1e6 * np.max(s[sl]):>15.2f}")
    if not result.positions_only:
        print(f"{'TCP rotation':<18}{1e6 * np.max(np.abs(g[45:])):>17.2f} ur{1e6 * np.max(s[45:]):>12.2f} ur")
    for combination in result.report.weak:
        print(f"weakly determined: {combination.describe()}")
    print(f"wrote {args.out}")
    if args.urdf is not None:
        from hexapod.urdf_writer import write_urdf

        urdf, sidecar = write_urdf(calibrated, args.urdf)
        print(f"wrote {urdf} and {sidecar}")
    return 0
