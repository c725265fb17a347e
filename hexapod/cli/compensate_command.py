"""``hexapod compensate``: learn each strut's encoder compensation and write it to the model file."""

from __future__ import annotations

import argparse
from pathlib import Path

from hexapod.cli import _files


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``hexapod compensate``."""
    parser = subparsers.add_parser(
        "compensate",
        help="learn each strut's backlash and screw lead error (encoder compensation)",
        description="From a commissioning run with a reference (the recording's ref_x..ref_qw "
        "TCP poses, turned into strut lengths by IK), fit each strut's backlash play, "
        "cumulative lead-error table and periodic lead error (ISO 230-2 pitch-error "
        "compensation), with stds; or, with --no-reference, the backlash alone from the "
        "accelerometers at reversals. Writes the [compensation] section of a model file "
        "(keeping the other sections of --config); `estimate --config` applies it.",
    )
    parser.add_argument("recording", type=Path, help="six-strut commissioning run (.csv or .npz)")
    parser.add_argument("--out", type=Path, required=True, help="model file to write (.toml)")
    parser.add_argument("--config", type=Path, default=None,
                        help="the machine's model file so far; its other sections are kept")
    parser.add_argument("--no-reference", action="store_true",
                        help="learn the backlash from the accelerometers alone (no lead error)")
    parser.add_argument("--harmonics", type=int, default=2,
                        help="periodic lead-error harmonics per strut (default 2)")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Learn, print a table, write the model file."""
    _files.check_model_output(args.out, config=args.config, inputs=(args.recording,))
    from hexapod.compensation import learn_backlash, learn_compensation
    from hexapod.config import load_config
    from hexapod.errors import DataError
    from hexapod.io import read_recording
    from hexapod.model import Hexapod
    from hexapod.model_file import write_model_file

    if not 0 <= args.harmonics <= 8:
        raise DataError(f"--harmonics: {args.harmonics}; expected 0..8")
    config = load_config(args.config)
    recording = read_recording(args.recording, channels=config.channels)
    leads = [e.screw_lead_m for e in config.encoders]
    if args.no_reference:
        compensations = learn_backlash(recording, screw_lead_m=leads)
    else:
        if recording.reference is None:
            raise DataError(f"{args.recording.name}: no reference columns ref_x..ref_qw; give a "
                            "commissioning run with a reference, or --no-reference")
        hexapod = Hexapod.from_geometry(config.geometry)
        compensations = learn_compensation(recording, hexapod, screw_lead_m=leads,
                                           harmonics=args.harmonics)
    print(f"{'strut':<7}{'backlash [um]':>16}{'lead amplitude [um]':>22}{'residual [um]':>15}")
    for i, c in enumerate(compensations):
        play = f"{c.backlash_m * 1e6:.2f} ± {c.backlash_std_m * 1e6:.2f}" \
            if c.backlash_identified else "not seen"
        amp = f"{c.lead_amplitudes_m[0] * 1e6:.2f}" if c.lead_amplitudes_m else "-"
        print(f"{i + 1:<7}{play:>16}{amp:>22}{c.residual_rms_m * 1e6:>15.2f}")
    tables = {"compensation": {f"strut{i + 1}": c.to_dict() for i, c in enumerate(compensations)}}
    path = write_model_file(args.out, tables, base=args.config,
                            header=f"Machine model file; [compensation] written by "
                                   f"`hexapod compensate {args.recording.name}`.")
    print(f"wrote {path}")
    return 0
