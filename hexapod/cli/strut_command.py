"""``hexapod strut``: fuse one strut's encoder and accelerometer recording."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from hexapod.cli import _files

if TYPE_CHECKING:
    import numpy as np

    from estimation.consistency.guard import GuardSpec
    from estimation.filters.models import StrutModelSpec
    from estimation.filters.strut_filter import FusedStrut
    from estimation.identification import StrutIdentification
    from hexapod.config import Config
    from hexapod.io.strut_recording import StrutRecording

__all__ = ["add_parser", "error_table", "fuse_recording", "guard_spec", "identify_recording", "run"]


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``hexapod strut``."""
    parser = subparsers.add_parser(
        "strut",
        help="fuse a single-strut recording (encoder + accelerometer) into strut-end motion",
        description="Read t, encoder, accel[, temperature][, reference] (.csv or .npz), identify "
        "the strut's model on the recording itself (mode, damping, noise; printed and recorded in "
        "the metadata), run the strut Kalman filter (or its RTS smoother) and write t, position, "
        "velocity, acceleration, position_std, velocity_std, nis, flags. With a reference "
        "column, print the error table of encoder alone vs fused.",
    )
    parser.add_argument("recording", type=Path, help="single-strut recording (.csv or .npz)")
    parser.add_argument("--out", type=Path, required=True, help="fused output (.csv or .npz)")
    parser.add_argument("--config", type=Path, default=None,
                        help="TOML config (default: the shipped one)")
    parser.add_argument("--smooth", action="store_true",
                        help="offline Rauch-Tung-Striebel smoothing instead of the causal filter")
    parser.add_argument("--no-identify", action="store_true",
                        help="run the config's [strut_bed] model instead of identifying the strut "
                        "on the recording")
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
def _fused_flags() -> dict[int, str]:
    from estimation.filters.strut_filter import FLAGS

    return {bit: name.replace("_", " ") for name, bit in FLAGS.items()}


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


def identify_recording(recording: StrutRecording, config: Config) -> StrutIdentification:
    """The strut's model identified on ``recording``.

    Known, not fitted: the accelerometer's response (its data sheet) and the
    screw's nut process (``[strut_bed]``).

    A recording identification cannot use (too short, no rest at the start)
    gives the conservative model, marked not identified, with the reason.
    """
    from threadpoolctl import threadpool_limits

    from estimation.errors import DataError
    from estimation.identification import identify_strut, unidentified

    sensor = config.accelerometer
    r_encoder = config.strut_bed.model.r_encoder
    try:
        with threadpool_limits(limits=1, user_api="blas"):
            return identify_strut(recording.t, recording.encoder, _accel_m_s2(recording, config),
                                  r_encoder=r_encoder, accel_bandwidth_hz=sensor.bandwidth_hz,
                                  accel_bandwidth_order=min(sensor.bandwidth_order, 4),
                                  known=config.strut_bed.model,
                                  mode_range_hz=_mode_range(config),
                                  screw_lead_m=config.encoder.screw_lead_m)
    except DataError as exc:
        dt = float(recording.t[1] - recording.t[0]) if recording.t.size > 1 else 1e-3
        return unidentified(str(exc), r_encoder=r_encoder, dt=dt, n_samples=recording.t.size)


def _mode_range(config: Config) -> tuple[float, float]:
    from hexapod.pipeline.settings import EstimatorSettings

    return EstimatorSettings.from_config(config).mode_range_hz[0]


def guard_spec(config: Config, spec: StrutModelSpec) -> GuardSpec:
    """The guard of one strut: its mode range's floor, the model file's nut process and the
    encoder's noise (:mod:`estimation.consistency.guard`)."""
    from estimation.consistency.guard import GuardSpec

    return GuardSpec(floor_hz=_mode_range(config)[0], nut_std_m=spec.nut_std_m,
                     noise_std_m=float(spec.r_encoder) ** 0.5)


def fuse_recording(recording: StrutRecording, config: Config, *, smooth: bool = False,
                   spec: StrutModelSpec | None = None, guard: bool = True) -> FusedStrut:
    """Run :func:`~estimation.filters.fuse_strut` on a recording with a config's settings.

    ``spec``: the strut's model (default the config's ``[strut_bed]`` one);
    ``guard``: hold the fused length within what the strut's physics allows of
    its encoder (:func:`~estimation.filters.guard_fused`).
    """
    from estimation.filters.strut_filter import fuse_strut, guard_fused

    spec = config.strut_bed.model if spec is None else spec
    accel = _accel_m_s2(recording, config)
    fused = fuse_strut(recording.t, recording.encoder, accel, spec=spec,
                       accelerometer=config.accelerometer,
                       temperature_c=recording.temperature,
                       gate_probability=config.strut_bed.gate_probability, smooth=smooth,
                       bias_std_m_s2=config.strut_bed.bias_std_m_s2)
    return guard_fused(fused, recording.encoder, accel, guard_spec(config, spec)) if guard else fused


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
    from hexapod.edge_rules import check_time_unit
    from hexapod.io.metadata import make_metadata
    from hexapod.io.strut_recording import read_strut_recording
    from hexapod.io.tables import write_table_atomic

    config = load_config(args.config)
    recording = read_strut_recording(args.recording, time_units=args.time_units,
                                     length_units=args.length_units)
    check_time_unit(recording.t, source=str(args.recording))
    spec, extra = None, {"model": "[strut_bed] of the config"}
    if not args.no_identify:
        from estimation.identification import format_identification
        from hexapod.io.metadata import json_safe

        ident = identify_recording(recording, config)
        print(format_identification([ident], names=["strut"]))
        spec = ident.spec
        extra = json_safe({"model": f"identified on {args.recording.name}",
                           "identification": ident.to_dict(include_frf=False)})
    fused = fuse_recording(recording, config, smooth=args.smooth, spec=spec)
    write_table_atomic(args.out, {
        "t": fused.t, "position": fused.position, "velocity": fused.velocity,
        "acceleration": fused.acceleration, "position_std": fused.position_std,
        "velocity_std": fused.velocity_std, "nis": fused.nis, "flags": fused.flags,
    }, metadata=make_metadata("strut", FUSED_COLUMNS, command=_files.command_line(args),
                              flags=_fused_flags(), extra=extra))
    kind = "smoothed" if args.smooth else "filtered"
    print(f"wrote {args.out}: {fused.t.size} samples {kind}, {fused.n_gated} gated, "
          f"{int(np.count_nonzero(fused.flags))} flagged")
    if recording.reference is not None:
        print(error_table(recording, fused))
    return 0
