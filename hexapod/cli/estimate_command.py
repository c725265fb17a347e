"""``hexapod estimate``: TCP poses from a six-strut recording, and the accuracy table."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from hexapod.cli import _files

if TYPE_CHECKING:
    from hexapod.io.recording import Recording
    from hexapod.model import Hexapod
    from hexapod.pipeline.identify import MachineIdentification
    from hexapod.pipeline.settings import EstimatorSettings

#: Recordings longer than this many samples get a progress bar.
PROGRESS_MIN_SAMPLES = 20_000


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``hexapod estimate``."""
    parser = subparsers.add_parser(
        "estimate",
        help="estimate TCP poses from a recording (and print the accuracy table)",
        description="Fuse each strut's encoder and accelerometer, solve the forward "
        "kinematics and write t, x..qw, sx..srz, l1..l6, flags and the 21 covariance terms "
        "c_x_x..c_rz_rz (metadata, with the identified model, in <out>.json). Without an "
        "identified model (--model, or one in --config) each strut's model is first identified "
        "on the recording itself and printed. Where the recording has a reference pose, print "
        "TCP errors for encoder-only FK and the fused estimate (with --ablation also without "
        "the gravity/centripetal coupling) and the NEES.",
    )
    parser.add_argument("recording", type=Path,
                        help="recording (.csv or .npz), or a folder or glob of them (then --out "
                        "is a folder, one result per recording)")
    parser.add_argument("--out", type=Path, required=True, help="result file (or folder) to write")
    parser.add_argument("--smooth", action="store_true",
                        help="write the smoothed (offline) estimate instead of the causal one")
    parser.add_argument("--config", type=Path, default=None,
                        help="TOML configuration (machine geometry, sensors, filter tuning); "
                        "default: the default machine and its built-in tuning")
    parser.add_argument("--accel-units", choices=("m/s2", "V", "g"), default=None,
                        help="unit of the recording's accelerometer columns (default: the "
                        "config's, m/s2)")
    _files.add_unit_options(parser)
    parser.add_argument("--no-coupling", action="store_true",
                        help="do not remove the pose-dependent gravity/centripetal terms")
    parser.add_argument("--model", type=Path, default=None,
                        help="machine model file with the struts' identified models "
                        "(`hexapod identify`); default: identify on the recording itself")
    parser.add_argument("--no-identify", action="store_true",
                        help="without a model, run the conservative one (about encoder-only, "
                        "rows flagged NO_MODEL) instead of identifying on the recording")
    parser.add_argument("--ablation", action="store_true",
                        help="with a reference, also run the estimate without the coupling "
                        "(one more pass) for the accuracy table")
    parser.add_argument("--scheduler", default=None, metavar="ADDRESS",
                        help="many recordings: run them on this dask.distributed scheduler "
                        "(e.g. tcp://127.0.0.1:8786); default local processes")
    parser.add_argument("--processes", type=int, default=None,
                        help="many recordings, no scheduler: local worker processes (1: serial)")
    parser.set_defaults(func=run)


def _many(args: argparse.Namespace) -> int:
    """A folder or glob of recordings: one result each in the folder ``--out`` (hexapod.fleet)."""
    import functools

    from hexapod.errors import ConfigError
    from hexapod.fleet import estimate_file, estimate_many

    unsupported = [name for name, given in (("--model", args.model), ("--accel-units",
                   args.accel_units), ("--no-coupling", args.no_coupling), ("--ablation",
                   args.ablation), ("--no-identify", args.no_identify)) if given]
    if unsupported:
        raise ConfigError(f"{unsupported[0]}: not available with many recordings; put the machine "
                          "in --config (a model file) instead")
    _files.check_output_folder(args.out, inputs=(args.config,))
    job = functools.partial(estimate_file, config=None if args.config is None else str(args.config),
                            smooth=args.smooth)
    client = None
    if args.scheduler is not None:
        from dask.distributed import Client

        client = Client(args.scheduler, timeout="10s")
    try:
        report = estimate_many(str(args.recording), args.out, job=job, client=client,
                               processes=args.processes)
    finally:
        if client is not None:
            client.close()
    print(report.format_table())
    return 0 if not report.failed else 2


def _is_many(path: Path) -> bool:
    """A folder (not one named like a recording file) or a glob pattern: many recordings."""
    import glob

    return (path.is_dir() and path.suffix.lower() not in (".csv", ".npz")) or glob.has_magic(str(path))


def run(args: argparse.Namespace) -> int:
    """Estimate (identifying the struts first if needed), write the results, print the table."""
    if _is_many(args.recording):
        return _many(args)
    _files.check_output_file(args.out, inputs=(args.recording, args.config, args.model))
    from hexapod.config import load_config
    from hexapod.encoder_corrections import EncoderCorrections
    from hexapod.io import read_recording
    from hexapod.model import Hexapod
    from hexapod.pipeline.accuracy import format_table
    from hexapod.pipeline.evaluation import evaluate
    from hexapod.pipeline.identify import identify_machine, model_metadata, settings_with_model
    from hexapod.pipeline.results import write_trajectory
    from hexapod.pipeline.settings import EstimatorSettings

    config = load_config(args.config)
    hexapod = Hexapod.from_geometry(config.geometry)
    settings = EstimatorSettings.from_config(config)
    changes: dict[str, object] = {"coupling": not args.no_coupling}
    if args.accel_units is not None:
        changes["accel_units"] = args.accel_units
    settings = settings.with_changes(**changes)
    if args.model is not None:
        settings = settings_with_model(settings, args.model)
    # Read by the time rules the estimator will run with: a file it accepts is read.
    recording = read_recording(args.recording, rules=settings.time_rules)
    recording = _files.convert_recording(recording, time_units=args.time_units,
                                         length_units=args.length_units,
                                         rules=settings.time_rules)
    corrections = EncoderCorrections.from_config(config)
    if corrections.active:
        recording = corrections.apply(recording)
        _files.note(f"encoders corrected by the model file: {corrections.describe()}")
    _files.check_six_strut_units(recording, hexapod, accel_units=settings.accel_units,
                                 accelerometers=settings.accelerometers,
                                 warmup_s=settings.warmup_s)
    for line in recording.notes:
        _files.note(line)
    progress = len(recording) > PROGRESS_MIN_SAMPLES
    if recording.reference is None and not args.smooth:
        return _stream_out(args, hexapod, recording, settings, progress)
    identification = None
    if not settings.identified and not args.no_identify:
        identification = identify_machine(hexapod, recording, settings, progress=progress)
        _print_identification(args, identification)
        settings = identification.settings
    has_reference = recording.reference is not None
    evaluation = evaluate(hexapod, recording, settings, smooth=args.smooth,
                          ablation=has_reference and args.ablation, progress=progress,
                          identify=False)
    key = "fused, smoothed" if args.smooth else "fused, causal"
    if args.no_coupling:
        key += ", no coupling"
    trajectory = evaluation.trajectories[key]
    path = write_trajectory(args.out, trajectory, _files.command_line(args),
                            extra=model_metadata(settings, identification))
    _print_written(path, len(trajectory), key, trajectory.flag_counts(),
                   int((trajectory.flags != 0).sum()))
    if has_reference:
        print(format_table(evaluation.table))
    return 0


def _stream_out(args: argparse.Namespace, hexapod: Hexapod, recording: Recording,
                settings: EstimatorSettings, progress: bool) -> int:
    """No reference, causal: estimate and write in chunks (a long run's output is never held)."""
    import itertools

    from hexapod.pipeline import PoseEstimator
    from hexapod.pipeline.identify import model_metadata
    from hexapod.pipeline.results import write_trajectory_chunks

    estimator = PoseEstimator(hexapod, settings)
    chunks = estimator.run_chunks(recording, progress=progress,
                                  identify=not settings.identified and not args.no_identify)
    first = next(chunks)  # identification (if any) happens before the first chunk
    identification = estimator.identification
    if identification is not None:
        _print_identification(args, identification)
    key = "fused, causal" + ("" if estimator.settings.coupling else ", no coupling")
    written = write_trajectory_chunks(args.out, itertools.chain([first], chunks),
                                      _files.command_line(args),
                                      extra=model_metadata(estimator.settings, identification))
    _print_written(written.path, written.rows, key, written.flag_counts, written.flagged)
    return 0


def _print_identification(args: argparse.Namespace, identification: MachineIdentification) -> None:
    print(f"identified on {args.recording.name} ({identification.seconds:.1f} s):")
    print(identification.table())


def _print_written(path: Path, rows: int, key: str, counts: dict[str, int], flagged: int) -> None:
    print(f"wrote {path}: {rows} poses ({key}); {flagged} sample(s) flagged")
    if flagged:
        print("flags: " + ", ".join(f"{name} {n}" for name, n in counts.items()))
