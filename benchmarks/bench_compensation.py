"""Encoder compensation (backlash, lead error) on the hexapod twin: learned once, evaluated on others.

Run: ``python -m benchmarks.bench_compensation [--seeds 3] [--random-twins 3]`` (writes
benchmarks/results/compensation.json and compensation.md).

Commissioning: the twin's point-to-point ``"moves"`` path (struts over 32-46 mm,
reversing mid-move and between moves), seed 100, with the true strut
lengths as the reference (a laser interferometer per strut). Evaluation: the
default circle at other seeds. Rows, TCP position / orientation RMS:
(i) FK of the raw encoders, (ii) FK of the compensated encoders, (iii) fused
on compensated encoders, (iv) fused on raw encoders, (v) as (iii) with a
smaller nut-offset std in the filter (the default one assumes an
uncompensated screw), (vi)/(vii) FK and fused with the reference-free
backlash alone (learned from the accelerometers on a circle run, seed 99:
the take-up at the circle's reversals is seen; on the "moves" path the
estimate collapses to 1-2 µm, also reported).

Randomised twins: per strut backlash 2-20 µm, periodic lead error 1-6 µm at a
random phase, cumulative lead error +-6e-5; each learned on its own "moves"
run and evaluated on its circle.
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import replace

import numpy as np

from benchmarks._results import write_results
from estimation.compensation import fit_backlash_from_accelerometer
from estimation.sensors.encoder import EncoderSpec
from hexapod import Hexapod
from hexapod.compensation import compensate_recording, learn_backlash, learn_compensation, remaining_nut_std
from hexapod.pipeline import EstimatorSettings, PoseEstimator, encoder_only_poses
from hexapod.pipeline.accuracy import accuracy
from hexapod.twin.hexapod_twin import HexapodTwinSpec, simulate_hexapod
from kinematics.forward import ForwardSolver

COMMISSIONING = "moves"
GOALS = {"position": 0.5, "orientation": 0.6}
NUT_STDS_M = (3e-6, 1.5e-6)

ROWS = ("(i) encoder FK, raw", "(ii) encoder FK, compensated", "(iii) fused, compensated",
        "(iv) fused, raw", "(vi) encoder FK, backlash only (no reference)",
        "(vii) fused, backlash only (no reference)")


def random_twin(rng: np.random.Generator) -> HexapodTwinSpec:
    """The default twin with per-strut backlash and lead errors drawn at random."""
    base = HexapodTwinSpec()
    struts = []
    for strut in base.struts:
        encoder = replace(strut.encoder, lead_error_amplitude_m=float(rng.uniform(1e-6, 6e-6)),
                          lead_error_phase_rad=float(rng.uniform(0, 2 * np.pi)),
                          lead_error_slope=float(rng.uniform(-6e-5, 6e-5)))
        struts.append(replace(strut, backlash_m=float(rng.uniform(2e-6, 20e-6)), encoder=encoder))
    return replace(base, struts=tuple(struts))


def _settings_with_nut_std(std: float) -> EstimatorSettings:
    base = EstimatorSettings()
    return base.with_changes(filters=tuple(replace(f, nut_std_m=std) for f in base.filters))


def evaluate_run(hexapod: Hexapod, run, comps, backlash_only, solver, estimators) -> dict:
    """Accuracy (µm, µrad) of every row on one evaluation run."""
    rec = run.recording
    skip = int(np.searchsorted(rec.t - rec.t[0], EstimatorSettings().warmup_s))
    compensated = compensate_recording(rec, comps)
    blo = compensate_recording(rec, backlash_only)
    out = {}
    nees: dict[str, float] = {}

    def row(name, poses, covariances=None):
        acc = accuracy(poses, run.tcp_poses, covariances, skip=skip)
        out[name] = (acc.position_rms_um, acc.orientation_rms_urad)
        if covariances is not None:
            nees[name] = acc.nees_mean

    row(ROWS[0], encoder_only_poses(hexapod, rec, solver))
    row(ROWS[1], encoder_only_poses(hexapod, compensated, solver))
    row(ROWS[2], estimators["default"].run(compensated).poses)
    row(ROWS[3], estimators["default"].run(rec).poses)
    row(ROWS[4], encoder_only_poses(hexapod, blo, solver))
    row(ROWS[5], estimators["default"].run(blo).poses)
    for std in NUT_STDS_M:
        row(f"(v) fused, compensated, nut_std {std * 1e6:.1f} um",
            estimators[std].run(compensated).poses)
    std = remaining_nut_std(comps)
    fused = PoseEstimator(hexapod, _settings_with_nut_std(std), solver=solver).run(compensated)
    row("(viii) fused, compensated, nut_std as the compensation leaves", fused.poses,
        fused.covariances)
    out["_nees"] = (nees["(viii) fused, compensated, nut_std as the compensation leaves"], std)
    return out


def _table(results: list[dict]) -> tuple[dict, list[str]]:
    names = [n for n in results[0] if not n.startswith("_")]
    mean = {n: np.mean([r[n] for r in results], axis=0) for n in names}
    base = mean[ROWS[0]]
    lines = ["| row | position µm | orientation µrad | ratio pos | ratio rot |",
             "|---|---|---|---|---|"]
    for n in names:
        p, o = mean[n]
        lines.append(f"| {n} | {p:.2f} | {o:.2f} | {p / base[0]:.2f} | {o / base[1]:.2f} |")
    figures = {n: {"position_rms_um": float(mean[n][0]), "orientation_rms_urad": float(mean[n][1]),
                   "ratio_position": float(mean[n][0] / base[0]),
                   "ratio_orientation": float(mean[n][1] / base[1])} for n in names}
    nees, std = np.mean([r["_nees"] for r in results], axis=0)
    figures["nees_viii"], figures["nut_std_viii_m"] = float(nees), float(std)
    lines.append(f"\n(viii): nut_std {std * 1e6:.2f} µm (`hexapod.compensation.remaining_nut_std`), "
                 f"mean TCP NEES {nees:.2f} (one run's 95 % interval [1.24, 14.45]).")
    return figures, lines


def _learned(comps, spec: HexapodTwinSpec) -> list[str]:
    lines = ["| strut | backlash µm (true) | amplitude µm (true) | residual µm |", "|---|---|---|---|"]
    for i, (c, s) in enumerate(zip(comps, spec.struts, strict=True), start=1):
        lines.append(f"| {i} | {c.backlash_m * 1e6:.2f} ± {c.backlash_std_m * 1e6:.2f} "
                     f"({s.backlash_m * 1e6:.2f}) | {c.lead_amplitudes_m[0] * 1e6:.2f} ± "
                     f"{c.lead_amplitude_stds_m[0] * 1e6:.2f} "
                     f"({s.encoder.lead_error_amplitude_m * 1e6:.2f}) | "
                     f"{c.residual_rms_m * 1e6:.2f} |")
    return lines


def study(hexapod, spec, seeds, solver, estimators, *, tag: str) -> tuple[dict, list[str], list]:
    """Learn on the commissioning run of ``spec``, evaluate on circles at ``seeds``."""
    commissioning = simulate_hexapod(hexapod, COMMISSIONING, spec, seed=100, solver=solver)
    lead = EncoderSpec.paper_bed().screw_lead_m
    comps = learn_compensation(commissioning.recording, hexapod,
                               reference=commissioning.lengths, screw_lead_m=lead)
    free_run = simulate_hexapod(hexapod, "circle", spec, seed=99, solver=solver)
    backlash_only = learn_backlash(free_run.recording, screw_lead_m=lead)
    from_moves = learn_backlash(commissioning.recording, screw_lead_m=lead)
    results = [evaluate_run(hexapod, simulate_hexapod(hexapod, "circle", spec, seed=k,
                                                      solver=solver),
                            comps, backlash_only, solver, estimators) for k in seeds]
    figures, lines = _table(results)
    lines = [f"### {tag}", "", *lines, "", "Learned (with reference, on the commissioning run):",
             "", *_learned(comps, spec), "", "Reference-free backlash (circle seed 99), µm: "
             + ", ".join(f"{c.backlash_m * 1e6:.2f} ± {c.backlash_std_m * 1e6:.2f} "
                         f"({s.backlash_m * 1e6:.2f})"
                         for c, s in zip(backlash_only, spec.struts, strict=True)), "",
             f"Reference-free backlash on the {COMMISSIONING} run (fails, see docs), µm: "
             + ", ".join(f"{c.backlash_m * 1e6:.2f} ± {c.backlash_std_m * 1e6:.2f}"
                         for c in from_moves), ""]
    figures["learned"] = [c.to_dict() for c in comps]
    figures["backlash_reference_free_um"] = [c.backlash_m * 1e6 for c in backlash_only]
    figures["backlash_reference_free_moves_um"] = [c.backlash_m * 1e6 for c in from_moves]
    figures["backlash_true_um"] = [s.backlash_m * 1e6 for s in spec.struts]
    return figures, lines, [free_run]


def periodic_observability(run) -> list[str]:
    """What the reference-free fit makes of the periodic lead error on a circle."""
    rec = run.recording
    out = []
    for i in range(6):
        fit = fit_backlash_from_accelerometer(rec.t, rec.encoders[:, i], rec.accels[:, i],
                                              screw_lead_m=EncoderSpec.paper_bed().screw_lead_m,
                                              harmonics=1, window_s=0.3)
        out.append(f"{fit.periodic_amplitudes_m[0] * 1e6:.1f} ± {fit.periodic_stds_m[0] * 1e6:.1f}")
    speed = np.abs(np.gradient(run.lengths, rec.t, axis=0))
    lead = EncoderSpec.paper_bed().screw_lead_m
    accel = (2 * np.pi * speed / lead) ** 2 * 4e-6
    return ["Periodic lead error without a reference (per strut, µm; true 4.0): " + ", ".join(out),
            f"Its acceleration on the circle, (2π v/lead)² · 4 µm: RMS "
            f"{np.sqrt(np.mean(accel**2)):.2e} m/s², max {accel.max():.2e} m/s² (accelerometer "
            "vibration noise 1 mg = 9.8e-3 m/s²)."]


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=3, help="evaluation circles (default twin)")
    parser.add_argument("--random-twins", type=int, default=3, help="randomised twins")
    args = parser.parse_args(argv)
    start = time.perf_counter()
    hexapod = Hexapod.default()
    solver = ForwardSolver.from_model(hexapod.model, home=hexapod.geometry.home_pose)
    estimators = {"default": PoseEstimator(hexapod, solver=solver)}
    for std in NUT_STDS_M:
        estimators[std] = PoseEstimator(hexapod, _settings_with_nut_std(std), solver=solver)
    figures: dict = {"commissioning": f"{COMMISSIONING}, seed 100, true strut lengths",
                     "goals": GOALS}
    default_fig, lines, (free_run,) = study(hexapod, HexapodTwinSpec(), range(1, args.seeds + 1),
                                            solver, estimators,
                                            tag=f"Default twin, circle seeds 1..{args.seeds}")
    figures["default_twin"] = default_fig
    lines += [*periodic_observability(free_run), ""]
    rng = np.random.default_rng(2026)
    random_results = []
    for j in range(args.random_twins):
        spec = random_twin(rng)
        fig, more, _ = study(hexapod, spec, [1], solver, estimators,
                             tag=f"Randomised twin {j + 1}, circle seed 1")
        random_results.append(fig)
        lines += more
    figures["random_twins"] = random_results
    names = [n for n in random_results[0] if n.startswith("(")] if random_results else []
    if names:
        lines += [f"### Randomised twins, mean of {len(random_results)}", "",
                  "| row | ratio pos | ratio rot |", "|---|---|---|"]
        for n in names:
            rp = np.mean([r[n]["ratio_position"] for r in random_results])
            ro = np.mean([r[n]["ratio_orientation"] for r in random_results])
            lines.append(f"| {n} | {rp:.2f} | {ro:.2f} |")
    header = ["# Encoder compensation (backlash, lead error)", "",
              "`python -m benchmarks.bench_compensation "
              f"--seeds {args.seeds} --random-twins {args.random_twins}`; learned on the "
              f"`{COMMISSIONING}` path (seed 100) with the true strut lengths as reference, "
              "evaluated on the default circle. Ratios against (i). Goal: (iii) <= "
              f"{GOALS['position']}x position, <= {GOALS['orientation']}x orientation.", ""]
    figures["seconds"] = time.perf_counter() - start
    write_results("compensation", figures, "\n".join(header + lines))
    print("\n".join(header + lines))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
