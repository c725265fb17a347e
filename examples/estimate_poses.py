"""Estimate TCP poses and their uncertainty from a six-strut recording.

Model: each strut ``i`` has an encoder on the motor side and an accelerometer
at the strut end reading ``L̈_i − L_i|u̇_i|² − u_i·g`` (plus bias, scale and
noise). A Kalman filter per strut (motor side, nut offset, structural mode,
accelerometer bias) fuses the two after the pose-dependent terms are removed
using the previous pose; the six fused strut-end lengths go through the
forward kinematics, and their covariance through ``Σ_tcp = Ad J⁻¹ Σ_L J⁻ᵀ Adᵀ``
(local tangent, ``T_true = T_est · exp6(ξ)``).

Without a recording the example simulates one on the default machine (a
small circle). It shows both APIs: the streaming ``step`` a servo loop would
call, and the batch ``run`` with the offline smoother; with a reference it
prints the accuracy of each against FK of the encoders alone.

Run: ``python examples/estimate_poses.py [RECORDING.csv] [--radius-mm 20]``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin

from hexapod import Hexapod
from hexapod.io import read_recording
from hexapod.pipeline import (
    PoseEstimator,
    accuracy,
    encoder_only_poses,
    format_table,
    identify_machine,
)
from hexapod.twin.hexapod_twin import simulate_hexapod
from hexapod.twin.toolpath import make_toolpath


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description="Estimate TCP poses from a recording.")
    parser.add_argument("recording", nargs="?", type=Path, help="six-strut recording (.csv/.npz)")
    parser.add_argument("--radius-mm", type=float, default=20.0, help="simulated circle radius")
    parser.add_argument("--dwell-s", type=float, default=0.5, help="simulated rests")
    args = parser.parse_args(argv)

    hexapod = Hexapod.default()
    estimator = PoseEstimator(hexapod)
    if args.recording is not None:
        recording = read_recording(args.recording)
    else:
        g = hexapod.geometry
        toolpath = make_toolpath("circle", g.T_base_home * g.T_platform_tcp, dt=1e-4,
                                 radius=args.radius_mm * 1e-3, dwell=args.dwell_s)
        recording = simulate_hexapod(hexapod, toolpath, seed=1, solver=estimator.solver).recording
    print(f"{recording.source}: {len(recording)} samples at {1 / recording.dt:.0f} Hz")

    # Know the machine from its own data: each strut's dynamics identified on the
    # recording (a commissioning run; normally saved with `hexapod identify`).
    identification = identify_machine(hexapod, recording, solver=estimator.solver)
    print(identification.table())
    estimator.set_model(identification)

    # Streaming: one call per servo cycle (kept here to compare with the reference).
    estimator.set_dt(recording.dt)
    n = len(recording)
    poses, covariances = np.full((n, 7), np.nan), np.full((n, 6, 6), np.nan)
    for k in range(n):
        temps = None if recording.temperatures is None else recording.temperatures[k]
        estimate = estimator.step(recording.t[k], recording.encoders[k], recording.accels[k], temps)
        if estimate.ok:
            poses[k] = pin.SE3ToXYZQUAT(estimate.pose)
            covariances[k] = estimate.covariance
    sigma = np.sqrt(np.diag(estimate.covariance))
    print(f"last TCP position [mm]: {np.round(estimate.pose.translation * 1e3, 4)}, "
          f"1σ [µm]: {np.round(sigma[:3] * 1e6, 2)}, [µrad]: {np.round(sigma[3:] * 1e6, 2)}")

    # Batch, with the smoother (offline).
    smoothed = estimator.run(recording, smooth=True)
    if recording.reference is not None:
        skip = int(0.2 / recording.dt)
        ref = recording.reference
        print(format_table({
            "encoder only (FK)": accuracy(encoder_only_poses(hexapod, recording,
                                                             estimator.solver), ref, skip=skip),
            "fused, causal (streamed)": accuracy(poses, ref, covariances, skip=skip),
            "fused, smoothed": accuracy(smoothed.poses, ref, smoothed.covariances, skip=skip),
        }))
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
