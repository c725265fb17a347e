"""Six-strut part of ``bench_identify``: twins with struts unlike any default, identified on their own data.

Per seed a twin whose six struts are drawn at random (modes 20–150 Hz and
damping 0.01–0.08, log-uniform; accelerometer bias, tilt and scale error per
strut; the screw of the model file's encoder spec: C5 lead error, 8 µm play),
run along a gentle circle (100 mm/s, 1 m/s²) and a fast one (200 mm/s,
2 m/s²). On each run: FK of the raw encoders; the estimator with the struts
identified on the run itself (what ``hexapod estimate`` does without a model
file); the estimator told the true modes (the bound). Figures: fused/encoder
TCP RMS, mean NEES, per-axis RMS of e/σ, the identified modes' errors and the
identification time. The divergence case runs ``hexapod estimate`` itself on
a fast-path recording with no model file.
"""

from __future__ import annotations

import contextlib
import io
import tempfile
import time
from pathlib import Path

import numpy as np

from hexapod import Hexapod
from hexapod.cli.main import main as cli
from hexapod.io import read_results, write_recording
from hexapod.pipeline import (
    PoseEstimator,
    accuracy,
    encoder_only_poses,
    identify_machine,
    nees_interval,
    pose_errors,
)
from hexapod.twin.hexapod_twin import simulate_hexapod
from hexapod.twin.randomised import StrutRanges, random_twin, told_settings
from hexapod.twin.toolpath import MotionLimits, concatenate, make_toolpath
from kinematics.forward import ForwardSolver

#: Struts far from any default; the screw as the model file's encoder spec describes it.
RANGES = StrutRanges(backlash_m=(8e-6, 8e-6), lead_error_amplitude_m=(4e-6, 4e-6))
PATHS = {"gentle circle": MotionLimits(), "fast circle": MotionLimits(feed=0.2, accel=2.0, jerk=50.0)}
SKIP = 200  # the warm-up rows


def _scores(poses: np.ndarray, covariances: np.ndarray, reference: np.ndarray,
            encoder: dict) -> dict:
    a = accuracy(poses, reference, covariances, skip=SKIP)
    e = pose_errors(poses[SKIP:], reference[SKIP:])
    sigma = np.sqrt(np.diagonal(covariances[SKIP:], axis1=-2, axis2=-1))
    ok = np.isfinite(e).all(axis=1) & np.isfinite(sigma).all(axis=1)
    z_rms = np.sqrt(np.mean((e[ok] / sigma[ok]) ** 2, axis=0))
    return {"position_ratio": a.position_rms_um / encoder["position_um"],
            "orientation_ratio": a.orientation_rms_urad / encoder["orientation_urad"],
            "position_um": a.position_rms_um, "nees": a.nees_mean, "z_rms": z_rms.tolist()}


def six_struts(seeds: list[int]) -> dict:
    """Every seed on every path: encoder-only, identified and told figures."""
    hexapod = Hexapod.default()
    solver = ForwardSolver.from_model(hexapod.model, home=hexapod.geometry.home_pose)
    rows = []
    for seed in seeds:
        for path, limits in PATHS.items():
            spec = random_twin(seed, RANGES, limits=limits)
            rec = simulate_hexapod(hexapod, "circle", spec, seed=seed, solver=solver).recording
            enc = accuracy(encoder_only_poses(hexapod, rec, solver), rec.reference, skip=SKIP)
            encoder = {"position_um": enc.position_rms_um, "orientation_urad": enc.orientation_rms_urad}
            started = time.perf_counter()
            ident = identify_machine(hexapod, rec, solver=solver)
            seconds = time.perf_counter() - started
            row = {"seed": seed, "path": path, "encoder": encoder, "identify_s": seconds,
                   "true_hz": [s.mode_frequency_hz for s in spec.struts],
                   "true_damping": [s.mode_damping for s in spec.struts],
                   "excited": [bool(s.excited) for s in ident.struts],
                   "id_hz": [f.mode_frequency_hz for f in ident.settings.filters],
                   "id_damping": [f.mode_damping for f in ident.settings.filters]}
            for name, settings in (("identified", ident.settings), ("told", told_settings(spec))):
                out = PoseEstimator(hexapod, settings, solver=solver).run(rec, identify=False)
                row[name] = _scores(out.poses, out.covariances, rec.reference, encoder)
            rows.append(row)
    return {"rows": rows, "nees_interval": nees_interval(6, 1)}


def divergence_case(seed: int) -> dict:
    """``hexapod estimate REC --out OUT`` on a fast-path recording of a random twin, no model file."""
    hexapod = Hexapod.default()
    spec = random_twin(seed, RANGES, limits=PATHS["fast circle"])
    rec = simulate_hexapod(hexapod, "circle", spec, seed=seed).recording
    with tempfile.TemporaryDirectory() as folder:
        path = write_recording(Path(folder) / "fast.csv", rec)
        out = Path(folder) / "poses.csv"
        printed = io.StringIO()
        started = time.perf_counter()
        with contextlib.redirect_stdout(printed):
            status = cli(["estimate", str(path), "--out", str(out)])
        seconds = time.perf_counter() - started
        results = read_results(out)
        text = printed.getvalue().replace(f"{folder}/", "")  # where it wrote: no path of this run
    solver = ForwardSolver.from_model(hexapod.model, home=hexapod.geometry.home_pose)
    enc = accuracy(encoder_only_poses(hexapod, rec, solver), rec.reference, skip=SKIP)
    encoder = {"position_um": enc.position_rms_um, "orientation_urad": enc.orientation_rms_urad}
    scores = _scores(results.poses, results.covariances, rec.reference, encoder)
    return {"seed": seed, "status": status, "seconds": seconds, "printed": text,
            "true_hz": [s.mode_frequency_hz for s in spec.struts], **scores}


def timing_10s(seed: int = 3) -> dict:
    """Identification time of a ≥ 10 s, 1 kHz six-strut recording (helix then point moves)."""
    hexapod = Hexapod.default()
    solver = ForwardSolver.from_model(hexapod.model, home=hexapod.geometry.home_pose)
    g = hexapod.geometry
    home = g.T_base_home * g.T_platform_tcp
    path = concatenate(make_toolpath("helix", home, dt=1e-4, dwell=0.5),
                       make_toolpath("moves", home, dt=1e-4, dwell=0.5))
    rec = simulate_hexapod(hexapod, path, random_twin(seed, RANGES), seed=seed,
                           solver=solver).recording
    times = []
    for _ in range(3):
        started = time.perf_counter()
        identify_machine(hexapod, rec, solver=solver)
        times.append(time.perf_counter() - started)
    return {"duration_s": float(rec.t[-1] - rec.t[0]), "median_s": float(np.median(times)),
            "times_s": times}


def markdown(six: dict, divergence: dict, timing: dict) -> str:
    """The six-strut section of ``identify.md``."""
    rows = six["rows"]
    lo, hi = six["nees_interval"]
    lines = ["## Six struts, identified on their own recording",
             "",
             f"{len({r['seed'] for r in rows})} randomised twins (modes 20-150 Hz, damping "
             "0.01-0.08, per strut), two paths each. Fused/encoder TCP RMS ratio with the struts "
             "identified on the run itself vs told the true modes; mean NEES (one run's 95 % "
             f"interval [{lo:.2f}, {hi:.2f}]); per-axis RMS of e/σ (x y z rx ry rz).",
             "",
             "| seed | path | encoder [µm] | identified pos / rot | told pos / rot | NEES id. / told "
             "| e/σ RMS (identified) | identified struts | ident. [s] |",
             "|---|---|---:|---|---|---|---|---|---:|"]
    for r in rows:
        i, t = r["identified"], r["told"]
        z = " ".join(f"{v:.2f}" for v in i["z_rms"])
        lines.append(f"| {r['seed']} | {r['path']} | {r['encoder']['position_um']:.2f} | "
                     f"{i['position_ratio']:.3f} / {i['orientation_ratio']:.3f} | "
                     f"{t['position_ratio']:.3f} / {t['orientation_ratio']:.3f} | "
                     f"{i['nees']:.2f} / {t['nees']:.2f} | {z} | {sum(r['excited'])}/6 | "
                     f"{r['identify_s']:.1f} |")
    ratio = [r["identified"]["position_ratio"] for r in rows]
    told = [r["told"]["position_ratio"] for r in rows]
    within = sum(a <= 1.1 * b for a, b in zip(ratio, told, strict=True))
    f_err = [abs(f / ft - 1) for r in rows for f, ft, ok in
             zip(r["id_hz"], r["true_hz"], r["excited"], strict=True) if ok]
    z_all = np.array([r["identified"]["z_rms"] for r in rows])
    lines += ["",
              f"Identified position ratio within 10 % of the told one on {within} of {len(rows)} "
              f"runs; worst identified ratio {max(ratio):.3f} (never above 1.0: "
              f"{'yes' if max(ratio) <= 1.0 else 'no'}). Identified modes: frequency error median "
              f"{100 * np.median(f_err):.1f} %, worst {100 * max(f_err):.1f} % over "
              f"{len(f_err)} struts identified of {6 * len(rows)} (the others' modes were not "
              "excited by the path; they run the conservative model). Per-axis e/σ RMS over all "
              f"runs: {z_all.min():.2f} to {z_all.max():.2f}.",
              "",
              "### The divergence case through `hexapod estimate` (no model file)",
              "",
              f"Seed {divergence['seed']}, fast circle, modes "
              f"{', '.join(f'{f:.0f}' for f in divergence['true_hz'])} Hz: exit "
              f"{divergence['status']}, {divergence['seconds']:.1f} s; fused/encoder position "
              f"{divergence['position_ratio']:.3f}, orientation {divergence['orientation_ratio']:.3f}, "
              f"mean NEES {divergence['nees']:.2f}, e/σ RMS "
              f"{' '.join(f'{v:.2f}' for v in divergence['z_rms'])}.",
              "",
              "```", divergence["printed"].strip(), "```",
              "",
              "### Identification time",
              "",
              f"A {timing['duration_s']:.1f} s, 1 kHz six-strut recording: median "
              f"{timing['median_s']:.2f} s over 3 runs (goal 10 s).",
              ""]
    return "\n".join(lines)


__all__ = ["divergence_case", "markdown", "six_struts", "timing_10s"]
