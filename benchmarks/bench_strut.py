"""One strut: the paper's ladder on the twin, and the vectorised filter's speed.

``python -m benchmarks.bench_strut [--runs 20]`` writes
``benchmarks/results/strut.json`` and ``strut.md``: the ladder (std of
position error vs the laser, 20 seeded 300 mm out-and-back moves; each step
set up as the paper states, with second rows for other set-ups) beside the
paper's figures, the project filter's ratios to the encoder, the NIS
experiments (the paper's two ``Q``, a NIS-tuned ``q`` and ``q × 1e-4``, the
project filter), and the samples per second of the batched filter and of a
filterpy predict/update loop measured in the same run, with their largest
relative difference.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from benchmarks._results import median_seconds, write_results
from estimation.filters.kalman import run_filter
from estimation.filters.models import StrutModelSpec, strut_model
from hexapod.twin.ladder import (
    PAPER_FIGURES_M,
    VARIANT_OF,
    encoder_error_budget,
    paper_figure,
    run_ladder,
)
from hexapod.twin.strut_bed import StrutBedSpec, simulate_strut_bed
from tests.reference_filters import reference_filter


def speed(n_batch: int = 1000, n_samples: int = 1000, n_reference: int = 1000) -> dict[str, float]:
    """Samples/s of the batched filter vs filterpy, and their max relative difference."""
    bed = StrutBedSpec()
    run = simulate_strut_bed(bed, 0)
    model = strut_model(StrutModelSpec(), 1.0 / bed.sample_rate_hz)
    z1 = np.stack([run.encoder, run.accel], axis=-1)[:n_samples]
    rng = np.random.default_rng(1)
    z = z1 + rng.normal(size=(n_batch, *z1.shape)) * [1e-7, 1e-3]
    x0 = np.zeros(model.dim_x)
    x0[0] = run.encoder[0]
    P0 = np.diag([1e-14, 1e-8, 1e-4, 1e-11, 1e-6, 1e-12, 1e-8, 1e-4])
    # Medians of repeated calls: the first call of each also pays for page faults.
    t_batch = median_seconds(lambda: run_filter(model, z, x0, P0, keep_covariance=False),
                             repeats=5)
    t_ref = median_seconds(lambda: reference_filter(model, z[0, :n_reference], x0, P0),
                           repeats=3)
    batched = run_filter(model, z, x0, P0, keep_covariance=False)
    x_ref, P_ref = reference_filter(model, z[0, :n_reference], x0, P0)
    rel_x = np.abs(batched.x[0, :n_reference] - x_ref) / np.maximum(np.abs(x_ref), 1e-300)
    scale = np.abs(x_ref).max(axis=0)
    rel_x_scaled = float((np.abs(batched.x[0, :n_reference] - x_ref) / scale).max())
    full = run_filter(model, z[0, :n_reference], x0, P0)
    rel_P = float((np.abs(full.P - P_ref) / np.abs(P_ref).max(axis=0)).max())
    vectorised = n_batch * n_samples / t_batch
    reference = n_reference / t_ref
    return {"batch": n_batch, "samples_per_run": n_samples,
            "vectorised_samples_per_s": vectorised, "filterpy_samples_per_s": reference,
            "speed_ratio": vectorised / reference,
            "max_rel_diff_state": rel_x_scaled, "max_rel_diff_covariance": rel_P,
            "median_elementwise_rel_diff_state": float(np.median(rel_x))}


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=20)
    args = parser.parse_args(argv)
    bed = StrutBedSpec()
    ladder = run_ladder(bed, range(args.runs))
    pos = ladder.rms("position_std")
    vel = ladder.rms("velocity_std")
    hf = ladder.rms("above_2hz_std")
    enc = pos["encoder alone"]
    ratios = {
        "causal_position": pos["project filter"] / enc,
        "smoother_position": pos["project smoother"] / enc,
        "causal_above_2hz": hf["project filter"] / hf["encoder alone"],
        "smoother_above_2hz": hf["project smoother"] / hf["encoder alone"],
        "causal_velocity": vel["project filter"] / vel["differentiated encoder"],
        "smoother_velocity": vel["project smoother"] / vel["differentiated encoder"],
    }
    budgets = [encoder_error_budget(bed, simulate_strut_bed(bed, seed)) for seed in range(3)]
    budget = {k: float(np.sqrt(np.mean([b[k] ** 2 for b in budgets]))) for k in budgets[0]}
    sp = speed()
    figures = {"runs": args.runs, "position_std_m": pos, "paper_m": PAPER_FIGURES_M,
               "variant_of": VARIANT_OF,
               "velocity_std_m_s": vel, "above_2hz_std_m": hf, "ratios_to_encoder": ratios,
               "nis_fraction_outside_95": ladder.nis_outside, "nis_q": ladder.nis_q,
               "encoder_error_budget_m": budget, "speed": sp}
    lines = [f"# One strut: paper ladder on the twin ({args.runs} runs, 300 mm out and back)", "",
             "| step | twin, std of position error | paper | twin / paper |", "|---|---|---|---|"]
    for name, value in pos.items():
        paper = paper_figure(name)
        cell = f"{paper * 1e3:.4g} mm" if paper else "-"
        ratio = f"{value / paper:.2f}" if paper else "-"
        lines.append(f"| {name} | {value * 1e3:.4g} mm | {cell} | {ratio} |")
    lines += ["", "| project / encoder | ratio | bar |", "|---|---|---|"]
    bars = {"causal_position": 0.7, "smoother_position": 0.6, "causal_above_2hz": 0.3,
            "smoother_above_2hz": 0.3, "causal_velocity": 0.35, "smoother_velocity": 0.35}
    lines += [f"| {k} | {v:.3f} | <= {bars[k]} |" for k, v in ratios.items()]
    lines += ["", "NIS of the encoder innovation (1 dof), fraction above the 95 % bound 3.84 "
              "(paper: 3 of 1149 with Q = 1.0^2, about 90 % with Q = 0.01^2):", "",
              "| filter | outside |", "|---|---|"]
    lines += [f"| {k} | {v:.1%} |" for k, v in ladder.nis_outside.items()]
    lines += ["", "The paper's Q per step is the jerk density q = Q / T. 'paper KF, q = ...': "
              f"q tuned by NIS on run 0 ({ladder.nis_q[0]:g}) and q x 1e-4 ({ladder.nis_q[1]:g} "
              "(m/s^3)^2/Hz), inertial variance 1e-2 (m/s^2)^2, pre-corrected data.", "",
              "Encoder-alone error budget (std, first 3 runs): "
              + ", ".join(f"{k} {v * 1e6:.1f} um" for k, v in budget.items())
              + ". 'invisible' (screw error below 2 Hz + thermal growth) is what no "
              "accelerometer can see.",
              "", f"Vectorised filter: {sp['vectorised_samples_per_s']:.3g} samples/s "
              f"({sp['batch']} runs x {sp['samples_per_run']} samples) vs filterpy loop "
              f"{sp['filterpy_samples_per_s']:.3g} samples/s: {sp['speed_ratio']:.0f}x; "
              f"max relative difference {sp['max_rel_diff_state']:.1e} (state), "
              f"{sp['max_rel_diff_covariance']:.1e} (covariance)."]
    path = write_results("strut", figures, "\n".join(lines))
    print("\n".join(lines))
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
