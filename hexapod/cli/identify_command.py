"""``hexapod identify``: each strut's model from a recording, written to the machine model file."""

from __future__ import annotations

import argparse
from pathlib import Path

from hexapod.cli import _files


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``hexapod identify``."""
    parser = subparsers.add_parser(
        "identify",
        help="identify each strut's dynamics from a recording and write the machine model file",
        description="Fit each strut's model (structural mode, damping, noise densities, nut "
        "offset) to the recording's encoders and accelerometers, after removing the "
        "gravity/centripetal terms with the encoder-only pose. Prints a table, writes the "
        "[estimator] and [identification] sections of a model file (keeping the other sections "
        "of --config), and optionally a PNG report (measured vs fitted frequency response, NIS).",
    )
    parser.add_argument("recording", type=Path, help="six-strut recording (.csv or .npz)")
    parser.add_argument("--out", type=Path, required=True, help="model file to write (.toml)")
    parser.add_argument("--config", type=Path, default=None,
                        help="the machine's model file so far (geometry, sensors); its other "
                        "sections are kept in --out")
    parser.add_argument("--accel-units", choices=("m/s2", "V", "g"), default=None,
                        help="unit of the recording's accelerometer columns (default: the config's)")
    parser.add_argument("--report", type=Path, default=None,
                        help="write a PNG report of the identification here")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Identify, print the table, write the model file (and the report)."""
    _files.check_model_output(args.out, config=args.config, inputs=(args.recording,))
    if args.report is not None:
        _files.check_output_file(args.report, inputs=(args.recording, args.config, args.out),
                                 option="--report", suffixes=(".png",))
    from hexapod.config import load_config
    from hexapod.encoder_corrections import EncoderCorrections
    from hexapod.io import read_recording
    from hexapod.model import Hexapod
    from hexapod.model_file import write_model_file
    from hexapod.pipeline.identify import identify_machine
    from hexapod.pipeline.settings import EstimatorSettings

    config = load_config(args.config)
    settings = EstimatorSettings.from_config(config)
    if args.accel_units is not None:
        settings = settings.with_changes(accel_units=args.accel_units)
    # A DAQ file's channels through the model file's [channels], its stated units to SI.
    recording = read_recording(args.recording, channels=config.channels,
                               accel_units=settings.accel_units)
    recording = EncoderCorrections.from_config(config).apply(recording)
    hexapod = Hexapod.from_geometry(config.geometry)
    identification = identify_machine(hexapod, recording, settings, progress=True)
    print(identification.table())
    path = write_model_file(args.out, identification.model_tables(), base=args.config,
                            header=f"Machine model file; [estimator] and [identification] "
                                   f"written by `hexapod identify {args.recording.name}`.")
    print(f"wrote {path} ({identification.seconds:.1f} s to identify)")
    if args.report is not None:
        from estimation.identification import plot_identification

        print(f"wrote {plot_identification(identification.struts, args.report)}")
    return 0
