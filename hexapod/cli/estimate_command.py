"""``hexapod estimate``: TCP poses from a six-strut recording, and the accuracy table."""

from __future__ import annotations

import argparse
from pathlib import Path

from hexapod.io import read_recording, stds_from_covariances, write_results
from hexapod.model import Hexapod
from hexapod.pipeline.accuracy import format_table
from hexapod.pipeline.estimator import EstimatedTrajectory
from hexapod.pipeline.evaluation import evaluate
from hexapod.pipeline.settings import EstimatorSettings

#: Recordings longer than this many samples get a progress bar.
PROGRESS_MIN_SAMPLES = 20_000


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``hexapod estimate``."""
    parser = subparsers.add_parser(
        "estimate",
        help="estimate TCP poses from a recording (and print the accuracy table)",
        description="Fuse each strut's encoder and accelerometer, solve the forward "
        "kinematics and write t, x..qw, sx..srz, l1..l6, flags. Without an identified model "
        "(--model, or one in --config) each strut's model is first identified on the recording "
        "itself and printed. Where the recording has a reference pose, print TCP errors for "
        "encoder-only FK and the fused estimate (with --ablation also without the "
        "gravity/centripetal coupling) and the NEES.",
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
    parser.set_defaults(func=run)


def write_trajectory(path: Path, trajectory: EstimatedTrajectory, note: str) -> Path:
    """Write an :class:`EstimatedTrajectory` in the result format, atomically."""
    return write_results(path, trajectory.t, trajectory.poses,
                         stds_from_covariances(trajectory.covariances), trajectory.lengths,
                         trajectory.flags, header_comment=note)


def run(args: argparse.Namespace) -> int:
    """Estimate (identifying the struts first if needed), write the results, print the table."""
    from hexapod.config import load_config
    from hexapod.pipeline.identify import identify_machine, settings_with_model

    recording = read_recording(args.recording)
    config = load_config(args.config)
    hexapod = Hexapod.from_geometry(config.geometry)
    settings = EstimatorSettings.from_config(config)
    changes: dict[str, object] = {"coupling": not args.no_coupling}
    if args.accel_units is not None:
        changes["accel_units"] = args.accel_units
    settings = settings.with_changes(**changes)
    if args.model is not None:
        settings = settings_with_model(settings, args.model)
    progress = len(recording) > PROGRESS_MIN_SAMPLES
    identified = ""
    if not settings.identified and not args.no_identify:
        identification = identify_machine(hexapod, recording, settings, progress=progress)
        print(f"identified on {args.recording.name} ({identification.seconds:.1f} s):")
        print(identification.table())
        settings = identification.settings
        identified = "; struts identified on the recording"
    has_reference = recording.reference is not None
    evaluation = evaluate(hexapod, recording, settings, smooth=args.smooth,
                          ablation=has_reference and args.ablation, progress=progress,
                          identify=False)
    key = "fused, smoothed" if args.smooth else "fused, causal"
    if args.no_coupling:
        key += ", no coupling"
    trajectory = evaluation.trajectories[key]
    path = write_trajectory(args.out, trajectory,
                            f"hexapod estimate {args.recording.name}: {key}{identified}")
    flagged = int((trajectory.flags != 0).sum())
    print(f"wrote {path}: {len(trajectory)} poses ({key}); {flagged} sample(s) flagged")
    if flagged:
        counts = ", ".join(f"{name} {n}" for name, n in trajectory.flag_counts().items())
        print(f"flags: {counts}")
    if has_reference:
        print(format_table(evaluation.table))
    return 0
