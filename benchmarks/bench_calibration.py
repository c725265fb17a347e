"""Geometric calibration: recovery of a random true machine and the TCP accuracy it buys.

For each of ``SEEDS`` true machines (every anchor moved 10..50 um in a random
direction, strut length offsets and TCP offset translation 50 um std, TCP
rotation 50 urad std; :func:`hexapod.twin.true_machine.random_true_machine`)
around the default machine, a commissioning run is simulated on static
poses: the encoders read the true lengths less the true offsets plus 0.5 um
noise, a laser tracker (5 um + 2 ppm per axis, station 2 m from the machine;
optional 6-DoF probe 20 urad) reads the true TCP. ``N_POSES`` poses are picked
from 400 random workspace candidates by the D-optimal selection on the
*nominal* machine (what a user can plan). Reported: parameter recovery
(error after moving the truth into the calibration's gauge, and its z-score
against the reported std), TCP error at 100 held-out workspace poses
before/after, the static budget's geometry shares before/after, and a Monte
Carlo over the tracker noise and the number of poses.

Run: ``python -m benchmarks.bench_calibration`` (writes benchmarks/results/calibration.json and .md).
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from benchmarks._results import write_results
from hexapod.budget.figures import plot_before_after
from hexapod.budget.spec import sensor_sources
from hexapod.calibration.job import nominal_parameters
from hexapod.calibration.validation import (
    budget_comparison,
    held_out,
    iso_rows,
    simulate_reference,
    true_parameters,
)
from hexapod.geometry import HexapodGeometry
from hexapod.twin.instruments import LaserTracker
from hexapod.twin.true_machine import random_true_machine
from hexapod.workspace import DEFAULT_WORKSPACE
from kinematics import reachable_mask
from kinematics.calibration import ReferenceNoise, calibrate, choose_poses
from kinematics.calibration_model import gauge_aligned

FIGURES = Path(__file__).resolve().parent.parent / "docs" / "img"
SEEDS = 10
N_POSES = 40
ENCODER_STD_M = 0.5e-6
N_CANDIDATES = 400
N_HELD_OUT = 100


def _candidates(geometry: HexapodGeometry, n: int, rng: np.random.Generator) -> np.ndarray:
    poses = DEFAULT_WORKSPACE.sample(geometry, 2 * n, rng)
    ok = reachable_mask(geometry.base_anchors, geometry.platform_anchors, poses, geometry.limits)
    return poses[ok][:n]


def run_case(geometry, tracker, poses, seed, prior=False):
    rng = np.random.default_rng(1000 + seed)
    machine = random_true_machine(geometry, rng)
    data = simulate_reference(machine, geometry, poses, tracker, ENCODER_STD_M, rng)
    tcp_true = true_parameters(machine).tcp_poses(poses)
    noise = ReferenceNoise(ENCODER_STD_M, tracker.position_std(tcp_true),
                           tracker.orientation_std_rad or 0.0)
    nominal = nominal_parameters(geometry)
    guess = nominal.platform_poses(data.reference) if not data.positions_only else poses
    start = time.perf_counter()
    result = calibrate(nominal, data.encoders, data.reference, noise, guess=guess, prior=prior)
    seconds = time.perf_counter() - start
    truth = gauge_aligned(nominal, nominal.difference(true_parameters(machine)))
    err = (result.correction - truth)[result.free]
    z = err / result.std[result.free]
    held = DEFAULT_WORKSPACE.sample(geometry, N_HELD_OUT, rng)
    ho = held_out(machine, geometry, result.parameters, held, ENCODER_STD_M, rng)
    instrument_rms = float(np.sqrt(3 * np.mean(tracker.position_std(tcp_true) ** 2)))
    anchors = np.r_[6:42]
    return result, {
        "seed": seed, "seconds": seconds,
        "anchor_error_rms_um": 1e6 * float(np.sqrt(np.mean((result.correction - truth)[anchors] ** 2))),
        "offset_error_rms_um": 1e6 * float(np.sqrt(np.mean((result.correction - truth)[:6] ** 2))),
        "tcp_offset_error_rms_um": 1e6 * float(np.sqrt(np.mean((result.correction - truth)[42:45] ** 2))),
        "anchor_std_rms_um": 1e6 * float(np.sqrt(np.mean(result.std[anchors] ** 2))),
        "z_rms": float(np.sqrt(np.mean(z**2))),
        "true_anchor_error_rms_um": 1e6 * float(np.sqrt(np.mean(truth[anchors] ** 2))),
        "held_out_before_um": 1e6 * ho.rms_before, "held_out_after_um": 1e6 * ho.rms_after,
        "instrument_rms_um": 1e6 * instrument_rms, "after_over_instrument": ho.rms_after / instrument_rms,
        "position_rms_um": 1e6 * result.position_rms_m, "chi2_per_dof": result.chi2_per_dof,
        "o1": result.report.observability, "weak": len(result.report.weak),
    }


def main() -> None:
    geometry = HexapodGeometry.default()
    nominal = nominal_parameters(geometry)
    rng = np.random.default_rng(0)
    candidates = _candidates(geometry, N_CANDIDATES, rng)
    figures: dict = {"seeds": SEEDS, "n_poses": N_POSES, "encoder_std_um": 1e6 * ENCODER_STD_M,
                     "note": "static poses; encoders = true lengths - true offsets + noise"}
    md = ["# Geometric calibration", "",
          f"Static poses, {SEEDS} random true machines (anchors off 10-50 um), {N_POSES} poses chosen "
          f"from {len(candidates)} workspace candidates by D-optimal selection on the nominal machine, "
          f"{N_HELD_OUT} held-out poses. Encoder noise 0.5 um; tracker 5 um + 2 ppm per axis. "
          "Machine shared with other jobs: times are indicative.", ""]
    sources = sensor_sources()
    selections = {}
    cases = (("6-DoF tracker (20 urad)", LaserTracker(orientation_std_rad=20e-6), False),
             ("6-DoF tracker (20 urad), with prior", LaserTracker(orientation_std_rad=20e-6), True),
             ("tracker, positions only", LaserTracker(), False),
             ("tracker, positions only, with prior", LaserTracker(), True))
    for label, tracker, prior in cases:
        po = tracker.positions_only
        start = time.perf_counter()
        if po not in selections:
            planned = ReferenceNoise(ENCODER_STD_M, tracker.std_m, tracker.orientation_std_rad or 0.0)
            selections[po] = choose_poses(nominal, candidates, N_POSES, planned, positions_only=po)
        selection = selections[po]
        select_s = time.perf_counter() - start
        poses = candidates[selection.indices]
        rows, results = [], []
        for seed in range(SEEDS):
            result, row = run_case(geometry, tracker, poses, seed, prior)
            rows.append(row)
            results.append(result)
        comparison = budget_comparison(geometry, sources, results[0].covariance, positions_only=po)
        keys = [k for k in rows[0] if k != "seed"]
        median = {k: float(np.median([r[k] for r in rows])) for k in keys}
        worst = {k: float(np.max([r[k] for r in rows])) for k in keys}
        figures[label] = {"selection_seconds": select_s, "selection_o1": selection.observability,
                          "median": median, "worst": worst, "per_seed": rows,
                          "geometry_share_before": comparison.geometry_share(comparison.before),
                          "geometry_share_after": comparison.geometry_share(comparison.after),
                          "budget_rows": comparison.rows(),
                          "weak_combinations_seed0": [c.describe() for c in results[0].report.weak]}
        md += [f"## {label}", "",
               f"Pose selection O1 = {selection.observability:.3g} ({select_s:.1f} s).", "",
               "| figure | median | worst of seeds |", "|---|---:|---:|"]
        for k in ("held_out_before_um", "held_out_after_um", "instrument_rms_um",
                  "after_over_instrument", "anchor_error_rms_um", "anchor_std_rms_um",
                  "offset_error_rms_um", "tcp_offset_error_rms_um",
                  "true_anchor_error_rms_um", "z_rms", "chi2_per_dof", "weak", "seconds"):
            md.append(f"| {k} | {median[k]:.3g} | {worst[k]:.3g} |")
        md += ["", f"Budget at home, position share of the geometry sources: "
               f"{100 * figures[label]['geometry_share_before']:.1f} % before, "
               f"{100 * figures[label]['geometry_share_after']:.1f} % after (seed 0's covariance).",
               "",
               "| source | before [um] | before [%] | after [um] | after [%] |", "|---|---:|---:|---:|---:|"]
        md += [f"| {r['source']} | {r['before_um']:.2f} | {r['before_share_pct']:.1f} | "
               f"{r['after_um']:.2f} | {r['after_share_pct']:.1f} |" for r in comparison.rows()]
        md += ["", "Weakly determined combinations (seed 0): "
               + ("; ".join(figures[label]["weak_combinations_seed0"]) or "none"), ""]
        if not prior:
            machine = random_true_machine(geometry, np.random.default_rng(1000))  # seed 0's machine
            iso = iso_rows(machine, geometry, results[0].parameters, encoder_std_m=ENCODER_STD_M)
            figures[label]["iso"] = iso
            md += ["ISO figures of seed 0's true machine driven by the nominal (before) and the "
                   "calibrated (after) model, static, encoder noise only:", "",
                   "| figure | before [um] | after [um] |", "|---|---:|---:|"]
            md += [f"| {r['figure']} | {r['before_um']:.2f} | {r['after_um']:.2f} |" for r in iso]
            md.append("")
            if not po:
                FIGURES.mkdir(parents=True, exist_ok=True)
                plot_before_after(comparison.before, comparison.after, FIGURES / "calibration_budget.png")
                md += ["![budget before/after](../../docs/img/calibration_budget.png)", ""]
    # Monte Carlo over the instrument and the number of poses (positions only, 3 machines each).
    mc = []
    md += ["## What a calibration is worth per instrument and pose count (positions only, 3 machines)", "",
           "| tracker std [um] | poses | held-out after [um] (median) | instrument RMS [um] | ratio "
           "| anchor error [um] | offset error [um] |",
           "|---:|---:|---:|---:|---:|---:|---:|"]
    for n_poses in (20, 40, 80):
        for std in (1e-6, 5e-6, 20e-6):
            tracker = LaserTracker(std_m=std)
            sel = choose_poses(nominal, candidates, n_poses, ReferenceNoise(ENCODER_STD_M, std),
                               positions_only=True, exchange_passes=1)
            rows = [run_case(geometry, tracker, candidates[sel.indices], s)[1] for s in range(3)]
            after = float(np.median([r["held_out_after_um"] for r in rows]))
            inst = float(np.median([r["instrument_rms_um"] for r in rows]))
            anchor = float(np.median([r["anchor_error_rms_um"] for r in rows]))
            offset = float(np.median([r["offset_error_rms_um"] for r in rows]))
            mc.append({"tracker_std_um": 1e6 * std, "n_poses": n_poses, "held_out_after_um": after,
                       "instrument_rms_um": inst, "anchor_error_rms_um": anchor,
                       "offset_error_rms_um": offset})
            md.append(f"| {1e6 * std:g} | {n_poses} | {after:.2f} | {inst:.2f} | {after / inst:.2f} "
                      f"| {anchor:.1f} | {offset:.1f} |")
    figures["monte_carlo"] = mc
    path = write_results("calibration", figures, "\n".join(md))
    print("\n".join(md))
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
