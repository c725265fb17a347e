"""``hexapod strut``: fuse one strut's encoder and accelerometer recording."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from hexapod.cli import _files

if TYPE_CHECKING:
    import numpy as np

    from estimation.filters.strut_filter import FusedStrut
    from hexapod.config import Config
    from hexapod.io.strut_recording import StrutRecording

__all__ = ["add_parser", "error_table", "fuse_recording", "run"]


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``hexapod strut``."""
    parser = subparsers.add_parser(
        "strut",
        help="fuse a single-strut recording (encoder + accelerometer) into strut-end motion",
        description="Read t, encoder, accel[, temperature][, reference] (.csv or .npz), run the "
        "strut Kalman filter (or its RTS smoother) and write t, position, velocity, "
        "acceleration, position_std, velocity_std, nis, flags. With a reference column, "
        "print the error table of encoder alone vs fused.",
    )
    parser.add_argument("recording", type=Path, help="single-strut recording (.csv or .npz)")
    parser.add_argument("--out", type=Path, required=True, help="fused output (.csv or .npz)")
    parser.add_argument("--config", type=Path, default=None,
                        help="TOML config (default: the shipped one)")
    parser.add_argument("--smooth", action="store_true",
                        help="offline Rauch-Tung-Striebel smoothing instead of the causal filter")
    _files.add_unit_options(parser)
    parser.set_defaults(func=run)


#: Column name -> (unit, description) of the fused output.
FUSED_COLUMNS: dict[str, tuple[str, str]] = {
    "t": ("s", "sample time"),
    "position": ("m", "fused strut-end position"),
    "velocity": ("m/s", "fused strut-end velocity"),
    "acceleration": ("m/s2", "fused strut-end acceleration"),
    "position_std": ("m", "standard deviation of position"),
    "velocity_std": ("m/s", "standard deviation of velocity"),
    "nis": ("", "normalised innovation squared of the encoder update"),
    "flags": ("", "bits (see 'flags')"),
}
FUSED_FLAGS: dict[int, str] = {1: "encoder missing", 2: "encoder gated", 4: "accelerometer missing",
                               8: "accelerometer saturated", 16: "accelerometer gated"}


def _accel_m_s2(recording: StrutRecording, config: Config) -> np.ndarray:
    import numpy as np

    from estimation.sensors.accelerometer import volts_to_acceleration
    from estimation.sensors.units import g_to_m_s2

    accel = recording.accel
    units = config.strut_bed.accel_units
    out = accel.copy()
    finite = np.isfinite(accel)
    if units == "V":
        out[finite] = volts_to_acceleration(accel[finite], config.accelerometer)
    elif units == "g":
        out[finite] = g_to_m_s2(accel[finite])
    return out


def fuse_recording(recording: StrutRecording, config: Config, *, smooth: bool = False
                   ) -> FusedStrut:
    """Run :func:`~estimation.filters.fuse_strut` on a recording with a config's settings."""
    from estimation.filters.strut_filter import fuse_strut

    return fuse_strut(recording.t, recording.encoder, _accel_m_s2(recording, config),
                      spec=config.strut_bed.model, accelerometer=config.accelerometer,
                      temperature_c=recording.temperature,
                      gate_probability=config.strut_bed.gate_probability, smooth=smooth,
                      bias_std_m_s2=config.strut_bed.bias_std_m_s2)


def error_table(recording: StrutRecording, fused: FusedStrut) -> str:
    """Text table: std of position [µm] and velocity [mm/s] error vs the reference."""
    import numpy as np

    ref = recording.reference
    t = recording.t
    ok = np.isfinite(ref) & np.isfinite(recording.encoder)
    # The reference, like a laser, counts from its first reading.
    ref = ref - ref[ok][0]
    ref_v = np.gradient(ref, t)
    enc = recording.encoder - recording.encoder[ok][0]
    enc_v = np.gradient(enc, t)
    pos = fused.position - fused.position[0]
    rows = [("encoder alone", enc - ref, enc_v - ref_v), ("fused", pos - ref, fused.velocity - ref_v)]
    lines = [f"{'':<16}{'position std [um]':>20}{'velocity std [mm/s]':>22}"]
    for name, ep, ev in rows:
        good = ok & np.isfinite(ep) & np.isfinite(ev)
        lines.append(f"{name:<16}{np.std(ep[good]) * 1e6:>20.2f}{np.std(ev[good]) * 1e3:>22.3f}")
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    """Fuse, write atomically, print the summary (and the error table with a reference)."""
    _files.check_output_file(args.out, inputs=(args.recording, args.config))
    import numpy as np

    from hexapod.config import load_config
    from hexapod.io.metadata import make_metadata
    from hexapod.io.strut_recording import read_strut_recording
    from hexapod.io.tables import write_table_atomic
    from hexapod.io.units import check_time_unit

    config = load_config(args.config)
    recording = read_strut_recording(args.recording, time_units=args.time_units,
                                     length_units=args.length_units)
    check_time_unit(recording.t, source=str(args.recording))
    fused = fuse_recording(recording, config, smooth=args.smooth)
    write_table_atomic(args.out, {
        "t": fused.t, "position": fused.position, "velocity": fused.velocity,
        "acceleration": fused.acceleration, "position_std": fused.position_std,
        "velocity_std": fused.velocity_std, "nis": fused.nis, "flags": fused.flags,
    }, metadata=make_metadata("strut", FUSED_COLUMNS, command=_files.command_line(args),
                              flags=FUSED_FLAGS))
    kind = "smoothed" if args.smooth else "filtered"
    print(f"wrote {args.out}: {fused.t.size} samples {kind}, {fused.n_gated} gated, "
          f"{int(np.count_nonzero(fused.flags))} flagged")
    if recording.reference is not None:
        print(error_table(recording, fused))
    return 0
