"""``hexapod estimate``: TCP poses from a six-strut recording, and the accuracy table."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from hexapod.cli import _files

if TYPE_CHECKING:
    from hexapod.pipeline.identify import MachineIdentification
    from hexapod.pipeline.service import EstimateRequest


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``hexapod estimate``."""
    parser = subparsers.add_parser(
        "estimate",
        help="estimate TCP poses from a recording (and print the accuracy table)",
        description="Fuse each strut's encoder and accelerometer, solve the forward "
        "kinematics and write t, x..qw, sx..srz, l1..l6, flags and the 21 covariance terms "
        "c_x_x..c_rz_rz (metadata, with the identified model, in <out>.json, or inside a "
        ".parquet or .npz). Without an "
        "identified model (--model, or one in --config) each strut's model is first identified "
        "on the recording itself and printed. Where the recording has a reference pose, print "
        "TCP errors for encoder-only FK and the fused estimate (with --ablation also without "
        "the gravity/centripetal coupling) and the NEES.",
    )
    parser.add_argument("recording", type=Path,
                        help="recording (.csv, .npz, .parquet, .tdms, .mf4/.mdf, .h5/.hdf5), or a "
                        "folder or glob of them (then --out is a folder, one result per recording)")
    parser.add_argument("--out", type=Path, required=True,
                        help="result file (.csv, .npz, or .parquet: written in row groups, for "
                        "long runs), or folder, to write")
    parser.add_argument("--channels", type=_channel_map, default=None, metavar="MAP",
                        help="which channel of the file is which column, over the model file's "
                        "[channels]: enc1=Strut1/Position,acc1=Strut1/Accel,... (columns t, "
                        "enc1..6, acc1..6, temp1..6, ref_x..ref_qw)")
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
                        help="the machine model file, holding the struts' identified models "
                        "(`hexapod identify --out`): the whole machine comes from it (geometry, "
                        "sensors, calibration, compensation), as with --config; give one of the "
                        "two (both only if the same file); default: identify on the recording")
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


def request_of(args: argparse.Namespace) -> EstimateRequest:
    """The estimate the command line asks for (the same for one recording and for many)."""
    from hexapod.pipeline.service import EstimateRequest

    return EstimateRequest(smooth=args.smooth, coupling=False if args.no_coupling else None,
                           accel_units=args.accel_units, time_units=args.time_units,
                           length_units=args.length_units,
                           model=None if args.model is None else str(args.model),
                           identify=not args.no_identify, ablation=args.ablation,
                           channels=args.channels or {})


def _channel_map(text: str) -> dict[str, str]:
    """argparse type of ``--channels``: COLUMN=CHANNEL pairs, checked."""
    from hexapod.errors import HexapodError
    from hexapod.io.channels import parse_channel_map

    try:
        return parse_channel_map(text)
    except HexapodError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _many(args: argparse.Namespace, request: EstimateRequest) -> int:
    """A folder or glob of recordings: one result each in the folder ``--out`` (hexapod.fleet)."""
    import functools

    from hexapod.fleet import estimate_file, estimate_many
    from hexapod.pipeline.service import check_request

    # A bad model file is one error here, not one per recording in the workers.
    check_request(args.config, request)
    _files.check_output_folder(args.out, inputs=(args.config, args.model))
    job = functools.partial(estimate_file, config=None if args.config is None else str(args.config),
                            request=request)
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

    return ((path.is_dir() and path.suffix.lower() not in _files.RECORDING_SUFFIXES)
            or glob.has_magic(str(path)))


def run(args: argparse.Namespace) -> int:
    """Estimate (identifying the struts first if needed), write the results, print the table."""
    request = request_of(args)
    if _is_many(args.recording):
        return _many(args, request)
    _files.check_output_file(args.out, inputs=(args.recording, args.config, args.model))
    from hexapod.pipeline.accuracy import format_table
    from hexapod.pipeline.service import Machine, estimate_file, write_outcome_lines

    machine = Machine.load(args.config, request)
    outcome = estimate_file(args.recording, args.out, machine, request,
                            command=_files.command_line(args), note=_files.note,
                            on_identified=lambda found: _print_identification(args, found))
    print("\n".join(write_outcome_lines(outcome)))
    if outcome.table:
        print(format_table(outcome.table))
    return 0


def _print_identification(args: argparse.Namespace, identification: MachineIdentification) -> None:
    print(f"identified on {args.recording.name} ({identification.seconds:.1f} s):")
    print(identification.table())
