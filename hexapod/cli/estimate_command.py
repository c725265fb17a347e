"""``hexapod estimate``: TCP poses from a six-strut recording, and the accuracy table."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from hexapod.cli import _files

if TYPE_CHECKING:
    from hexapod.pipeline.estimator import EstimatedTrajectory

#: Recordings longer than this many samples get a progress bar.
PROGRESS_MIN_SAMPLES = 20_000


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``hexapod estimate``."""
    parser = subparsers.add_parser(
        "estimate",
        help="estimate TCP poses from a recording (and print the accuracy table)",
        description="Fuse each strut's encoder and accelerometer, solve the forward "
        "kinematics and write t, x..qw, sx..srz, l1..l6, flags and the 21 covariance terms "
        "c_x_x..c_rz_rz (metadata in <out>.json). Where the recording has a "
        "reference pose, print TCP errors for encoder-only FK, fused causal, fused smoothed "
        "(with and without the gravity/centripetal coupling) and the NEES.",
    )
    parser.add_argument("recording", type=Path, help="recording (.csv or .npz)")
    parser.add_argument("--out", type=Path, required=True, help="result file to write")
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
    parser.set_defaults(func=run)


def write_trajectory(path: Path, trajectory: EstimatedTrajectory, command: str | None) -> Path:
    """Write an :class:`EstimatedTrajectory` in the result format (full covariance), atomically."""
    from hexapod.io import write_results

    return write_results(path, trajectory.t, trajectory.poses, None, trajectory.lengths,
                         trajectory.flags, covariances=trajectory.covariances, command=command)


def run(args: argparse.Namespace) -> int:
    """Estimate, write the result file, print the table if there is a reference."""
    _files.check_output_file(args.out, inputs=(args.recording, args.config))
    from hexapod.io import read_recording
    from hexapod.model import Hexapod
    from hexapod.pipeline.accuracy import format_table
    from hexapod.pipeline.evaluation import evaluate
    from hexapod.pipeline.settings import EstimatorSettings

    recording = read_recording(args.recording)
    hexapod = Hexapod.default()
    settings = EstimatorSettings()
    if args.config is not None:
        from hexapod.config import load_config

        config = load_config(args.config)
        hexapod = Hexapod.from_geometry(config.geometry)
        settings = EstimatorSettings.from_config(config)
    changes: dict[str, object] = {"coupling": not args.no_coupling}
    if args.accel_units is not None:
        changes["accel_units"] = args.accel_units
    settings = settings.with_changes(**changes)
    recording = _files.convert_recording(recording, time_units=args.time_units,
                                         length_units=args.length_units)
    _files.check_six_strut_units(recording, hexapod, accel_units=settings.accel_units,
                                 accelerometers=settings.accelerometers)
    for line in recording.notes:
        _files.note(line)
    has_reference = recording.reference is not None
    evaluation = evaluate(hexapod, recording, settings,
                          smooth=args.smooth or has_reference,
                          ablation=has_reference,
                          progress=len(recording) > PROGRESS_MIN_SAMPLES)
    key = "fused, smoothed" if args.smooth else "fused, causal"
    if args.no_coupling:
        key += ", no coupling"
    trajectory = evaluation.trajectories[key]
    path = write_trajectory(args.out, trajectory, _files.command_line(args))
    flagged = int((trajectory.flags != 0).sum())
    print(f"wrote {path}: {len(trajectory)} poses ({key}); {flagged} sample(s) flagged")
    if has_reference:
        print(format_table(evaluation.table))
    return 0
