"""Cases of ``bench_widened_twins``: one randomised single strut, one randomised machine, scored.

Each case runs what the user's command runs, with no model file and causal:
``hexapod strut``'s :func:`~hexapod.cli.strut_command.identify_recording` and
:func:`~hexapod.cli.strut_command.fuse_recording` on a bed run, ``hexapod
estimate``'s :func:`~hexapod.pipeline.evaluate` (identification on the
recording, then the causal estimate) on a machine run; beside it the encoder
alone and the project's filter told the true mode and damping (the "told"
figure, as ``bench_identification_safety`` and ``bench_identify`` compute it).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from estimation.errors import HexapodError
from estimation.faults.spec import SensorFault
from estimation.identification import StrutIdentification
from hexapod import Hexapod
from hexapod.cli.strut_command import fuse_recording, identify_recording
from hexapod.config import Config
from hexapod.io.strut_recording import StrutRecording
from hexapod.pipeline import evaluate, pose_errors
from hexapod.pipeline.evaluation import Evaluation
from hexapod.pipeline.settings import EstimatorSettings
from hexapod.twin.hexapod_twin import HexapodTwinSpec, simulate_hexapod
from hexapod.twin.randomised import StrutRanges, random_strut, random_twin, told_settings
from hexapod.twin.randomised_motion import MOVE_KINDS, random_move, random_toolpath
from hexapod.twin.strut_bed import StrutBedSpec, simulate_strut_bed
from hexapod.twin.toolpath import Trajectory
from kinematics.forward import ForwardSolver

#: The widened ranges every case draws from.
WIDE = StrutRanges.widened()
#: A row whose largest per-axis |e/σ| exceeds this is "beyond 5σ".
SIGMAS = 5.0


def _strut_cause(ident: StrutIdentification, true_hz: float, true_damping: float) -> str:
    if not ident.excited:
        return ident.message
    f, z = float(ident.spec.mode_frequency_hz), float(ident.spec.mode_damping)
    damping = f"damping {z:.4f} for {true_damping:.4f}"
    if abs(f / true_hz - 1) > 0.1:
        return f"mode identified at {f:.1f} Hz for {true_hz:.1f} Hz ({f / true_hz - 1:+.0%}), {damping}"
    return f"mode within 10 % ({f:.1f} Hz for {true_hz:.1f} Hz), {damping}"


def _bed_draws(bed: StrutBedSpec) -> dict:
    a = bed.accelerometer
    return {"mode_hz": bed.mode_frequency_hz, "damping": bed.mode_damping,
            "sample_rate_hz": bed.sample_rate_hz, "servo_bandwidth_hz": bed.servo_bandwidth_hz,
            "servo_damping": bed.servo_damping, "accel_bandwidth_hz": a.bandwidth_hz,
            "accel_order": a.bandwidth_order, "accel_noise_mg": 1e3 * a.vibration_noise_g,
            "backlash_um": 1e6 * bed.backlash_m,
            "lead_error_um": 1e6 * bed.encoder.lead_error_amplitude_m}


def single_strut(seed: int, config: Config) -> dict:
    """One widened bed (move kind cycling with the seed) through ``hexapod strut``'s functions."""
    rng = np.random.default_rng([seed, 0x51])
    kind = MOVE_KINDS[seed % len(MOVE_KINDS)]
    bed = replace(random_strut(rng, WIDE), move=random_move(rng, kind))
    run = simulate_strut_bed(bed, seed)
    rec = StrutRecording(t=run.t, encoder=run.encoder, accel=run.accel,
                         temperature=run.temperature, reference=run.laser)
    ref = rec.reference - rec.reference[0]
    enc = float(np.std(rec.encoder - rec.encoder[0] - ref))
    ident = identify_recording(rec, config)
    told_spec = replace(ident.spec, mode_frequency_hz=bed.mode_frequency_hz,
                        mode_damping=bed.mode_damping)
    errors, ratios, guarded = [], [], 0
    for spec in (ident.spec, told_spec):
        try:
            fused = fuse_recording(rec, config, spec=spec)
        except HexapodError as exc:  # what the command would exit with: no result
            errors.append(f"{type(exc).__name__}: {exc}")
            ratios.append(None)
            continue
        ratios.append(float(np.std(fused.position - fused.position[0] - ref)) / enc)
        if spec is ident.spec:
            guarded = int(np.count_nonzero(fused.flags.astype(np.int64) & (1 << 13)))
    ratio, told_ratio = ratios
    speed = float(np.abs(run.strut_end_velocity).max())
    return {"seed": seed, "kind": kind, **_bed_draws(bed),
            "floor_um_s": 1e6 * bed.floor_vibration_m_s2 / (2 * np.pi * bed.floor_vibration_hz),
            "floor_hz": bed.floor_vibration_hz, "stroke_mm": 1e3 * bed.move.stroke_m,
            "peak_speed_mm_s": 1e3 * speed,
            "lead_error_hz": speed / bed.encoder.screw_lead_m,
            "encoder_um": 1e6 * enc, "ratio": ratio, "told_ratio": told_ratio,
            "identified": bool(ident.excited),
            "identified_hz": float(ident.spec.mode_frequency_hz) if ident.excited else None,
            "guarded_rows": guarded, "error": "; ".join(errors) or None,
            "cause": _strut_cause(ident, bed.mode_frequency_hz, bed.mode_damping)}


def e_over_sigma(ev: Evaluation, reference: np.ndarray) -> dict:
    """Per-axis RMS of e/σ on the causal estimate's unflagged rows after the warm-up, and the
    count of those rows whose largest |e/σ| exceeds :data:`SIGMAS`."""
    traj = ev.trajectories["fused, causal"]
    e = pose_errors(traj.poses, reference)
    sigma = np.sqrt(np.diagonal(traj.covariances, axis1=-2, axis2=-1))
    ok = (traj.flags.astype(np.int64) == 0) & np.isfinite(e).all(axis=1) & np.isfinite(sigma).all(axis=1)
    ok[: ev.skip] = False
    z = e[ok] / sigma[ok]
    return {"z_rms": np.sqrt(np.mean(z**2, axis=0)).tolist() if z.size else [],
            "unflagged_rows": int(ok.sum()),
            "beyond_5_sigma": int(np.sum(np.abs(z).max(axis=1) > SIGMAS)) if z.size else 0,
            "flagged_rows": int(np.count_nonzero(traj.flags[ev.skip:]))}


def machine_case(hexapod: Hexapod, solver: ForwardSolver, spec: HexapodTwinSpec,
                 path: Trajectory, seed: int, settings: EstimatorSettings) -> dict:
    """One machine run through ``hexapod estimate``'s evaluation, identified and told."""
    twin = simulate_hexapod(hexapod, path, spec, seed=seed, solver=solver)
    rec = twin.recording
    speed = np.abs(np.gradient(twin.lengths, rec.t, axis=0)).max(axis=0)
    ev = evaluate(hexapod, rec, settings, solver=solver, smooth=False, ablation=False,
                  identify=True)
    told = evaluate(hexapod, rec, told_settings(spec, settings), solver=solver, smooth=False,
                    ablation=False, identify=False)
    enc, fused, bound = (ev.table["encoder only (FK)"], ev.table["fused, causal"],
                         told.table["fused, causal"])
    # Which strut costs what: each fused length's error against the true one, over the encoder's.
    after = slice(ev.skip, None)
    truth = twin.lengths[after]

    def rms(lengths: np.ndarray) -> np.ndarray:
        return np.sqrt(np.nanmean((lengths[after] - truth) ** 2, axis=0))

    enc_len = rms(rec.encoders)
    len_ratio = rms(ev.trajectories["fused, causal"].lengths) / enc_len
    told_len = rms(told.trajectories["fused, causal"].lengths) / enc_len
    faults = ev.trajectories["fused, causal"].faults
    struts = []
    for i, (s, ident) in enumerate(zip(spec.struts, ev.identification.struts, strict=True)):
        found = {} if faults is None else {
            f.name: int(np.count_nonzero(faults.offline_bits[i] & int(f))) for f in SensorFault
            if np.any(faults.offline_bits[i] & int(f))}
        struts.append({"strut": i + 1, "true_hz": s.mode_frequency_hz, "damping": s.mode_damping,
                       "identified": bool(ident.excited),
                       "identified_hz": float(ident.spec.mode_frequency_hz) if ident.excited else None,
                       "peak_speed_mm_s": 1e3 * float(speed[i]),
                       "length_ratio": float(len_ratio[i]), "told_length_ratio": float(told_len[i]),
                       "encoder_length_um": 1e6 * float(enc_len[i]), "faults": found,
                       "cause": _strut_cause(ident, s.mode_frequency_hz, s.mode_damping)})
    return {"seed": seed, "sample_rate_hz": spec.sample_rate_hz, "duration_s": float(rec.t[-1]),
            "floor_um_s": 1e6 * spec.floor_vibration_m_s2 / (2 * np.pi * spec.floor_vibration_hz),
            "floor_hz": spec.floor_vibration_hz,
            "encoder_um": enc.position_rms_um, "encoder_urad": enc.orientation_rms_urad,
            "position_ratio": fused.position_rms_um / enc.position_rms_um,
            "orientation_ratio": fused.orientation_rms_urad / enc.orientation_rms_urad,
            "told_position_ratio": bound.position_rms_um / enc.position_rms_um,
            "told_orientation_ratio": bound.orientation_rms_urad / enc.orientation_rms_urad,
            "nees": fused.nees_mean, **e_over_sigma(ev, rec.reference), "struts": struts}


def six_struts(seed: int, hexapod: Hexapod, solver: ForwardSolver,
               settings: EstimatorSettings) -> dict:
    """One widened machine (move kind cycling with the seed) on the default geometry."""
    spec = random_twin(seed, WIDE)
    g = hexapod.geometry
    move = random_toolpath(np.random.default_rng([seed, 0x6]), MOVE_KINDS[seed % len(MOVE_KINDS)],
                           g.T_base_home * g.T_platform_tcp,
                           1.0 / (spec.sample_rate_hz * spec.oversample))
    try:
        row = machine_case(hexapod, solver, replace(spec, limits=move.limits), move.trajectory,
                           seed, settings)
    except HexapodError as exc:  # what the command would exit with: no result
        row = {"seed": seed, "sample_rate_hz": spec.sample_rate_hz,
               "error": f"{type(exc).__name__}: {exc}", "struts": [],
               **dict.fromkeys(("position_ratio", "orientation_ratio", "told_position_ratio",
                                "told_orientation_ratio"))}
    a = spec.struts[0]
    return {"kind": move.kind, "size_mm": 1e3 * move.size_m, "feed_mm_s": 1e3 * move.limits.feed,
            "servo_bandwidth_hz": [s.servo_bandwidth_hz for s in spec.struts],
            "accel_bandwidth_hz": [s.accelerometer.bandwidth_hz for s in spec.struts],
            "accel_order": a.accelerometer.bandwidth_order, **row}


__all__ = ["SIGMAS", "WIDE", "e_over_sigma", "machine_case", "single_strut", "six_struts"]
