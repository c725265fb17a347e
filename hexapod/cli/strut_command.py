"""``hexapod strut``: fuse one strut's encoder and accelerometer recording."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from estimation.filters.strut_filter import FusedStrut, fuse_strut
from estimation.sensors.accelerometer import volts_to_acceleration
from estimation.sensors.units import g_to_m_s2
from hexapod.config import Config, load_config
from hexapod.io.strut_recording import StrutRecording, read_strut_recording
from hexapod.io.tables import write_table_atomic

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
    parser.set_defaults(func=run)


def _accel_m_s2(recording: StrutRecording, config: Config) -> np.ndarray:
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
    return fuse_strut(recording.t, recording.encoder, _accel_m_s2(recording, config),
                      spec=config.strut_bed.model, accelerometer=config.accelerometer,
                      temperature_c=recording.temperature,
                      gate_probability=config.strut_bed.gate_probability, smooth=smooth,
                      bias_std_m_s2=config.strut_bed.bias_std_m_s2)


def error_table(recording: StrutRecording, fused: FusedStrut) -> str:
    """Text table: std of position [µm] and velocity [mm/s] error vs the reference."""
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
    config = load_config(args.config)
    recording = read_strut_recording(args.recording)
    fused = fuse_recording(recording, config, smooth=args.smooth)
    write_table_atomic(args.out, {
        "t": fused.t, "position": fused.position, "velocity": fused.velocity,
        "acceleration": fused.acceleration, "position_std": fused.position_std,
        "velocity_std": fused.velocity_std, "nis": fused.nis, "flags": fused.flags,
    }, header_comment="hexapod strut: fused strut-end motion (m, m/s, m/s^2); flags: "
                      "1 enc missing, 2 enc gated, 4 acc missing, 8 acc saturated, 16 acc gated")
    kind = "smoothed" if args.smooth else "filtered"
    print(f"wrote {args.out}: {fused.t.size} samples {kind}, {fused.n_gated} gated, "
          f"{int(np.count_nonzero(fused.flags))} flagged")
    if recording.reference is not None:
        print(error_table(recording, fused))
    return 0
