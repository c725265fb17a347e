"""Forward kinematics on 6-6, 6-3 and 3-3 machines, each in m and in mm.

For every layout (``HexapodGeometry.symmetric`` with pair angles zeroed) and unit:

1. warm-started single solves along a smooth 1 kHz-like trajectory (median time, steps);
2. one batch of 10 000 workspace poses from home (time, worst error relative to the
   machine's length scale, steps).

The mm machine is the m machine with every length x 1000: equal steps and equal relative
errors are the point (the solver is unit-free). Run: ``python -m benchmarks.bench_anyhex``.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from benchmarks._results import median_seconds, write_results
from hexapod.geometry import DEFAULT_SYMMETRIC, HexapodGeometry
from hexapod.workspace import DEFAULT_WORKSPACE
from kinematics import ForwardSolver, minimal_model, reachable_mask, strut_lengths

LAYOUTS = {"6-6": {}, "6-3": {"platform_pair_angle": 0.0},
           "3-3": {"platform_pair_angle": 0.0, "base_pair_angle": 0.0}}
N_BATCH = 10_000
N_TRAJECTORY = 500


def _poses(geometry: HexapodGeometry) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(0)
    poses = DEFAULT_WORKSPACE.sample(geometry, 2 * N_BATCH, rng)
    poses = poses[reachable_mask(geometry.base_anchors, geometry.platform_anchors, poses,
                                 geometry.limits)][:N_BATCH]
    t = np.linspace(0, 0.5, N_TRAJECTORY)
    offsets = 0.5 * np.c_[np.sin(2 * np.pi * t), np.cos(2 * np.pi * t) - 1, np.sin(4 * np.pi * t),
                          np.sin(2 * np.pi * t), np.sin(6 * np.pi * t), np.cos(2 * np.pi * t) - 1]
    return poses, DEFAULT_WORKSPACE.poses_from_offsets(geometry, offsets)


def _relative_errors(truth: np.ndarray, got: np.ndarray, scale: float) -> tuple[float, float]:
    xi = np.array([pin.log6(pin.XYZQUATToSE3(a).inverse() * pin.XYZQUATToSE3(b)).vector
                   for a, b in zip(truth, got, strict=True)])
    return float(np.abs(xi[:, :3]).max() / scale), float(np.abs(xi[:, 3:]).max())


def run() -> dict[str, dict[str, float]]:
    figures: dict[str, dict[str, float]] = {}
    for layout, extra in LAYOUTS.items():
        g = HexapodGeometry.symmetric(**{**DEFAULT_SYMMETRIC, **extra}, degrees=True)
        batch_poses, path = _poses(g)
        for unit, k in (("m", 1.0), ("mm", 1000.0)):
            def scaled(x: np.ndarray, k: float = k) -> np.ndarray:
                return np.concatenate([k * x[..., :3], x[..., 3:]], axis=-1)
            a, b = k * g.base_anchors, k * g.platform_anchors
            solver = ForwardSolver.from_model(minimal_model(a, b), home=scaled(g.home_pose))
            L_path = strut_lengths(a, b, scaled(path))
            steps: list[int] = []
            start = scaled(path[0])

            def follow(L_path: np.ndarray = L_path, solver: ForwardSolver = solver,
                       steps: list[int] = steps, start: np.ndarray = start) -> None:
                solver.reset(start)
                steps.clear()
                for L in L_path:
                    steps.append(solver.solve(L).iterations)

            t_single = median_seconds(follow, repeats=5) / N_TRAJECTORY
            L_batch = strut_lengths(a, b, scaled(batch_poses))
            t_batch = median_seconds(lambda s=solver, L=L_batch: s.solve_batch(L), repeats=3)
            res = solver.solve_batch(L_batch)
            res.poses[:, :3] /= k
            err_t, err_r = _relative_errors(batch_poses, res.poses, g.length_scale)
            figures[f"{layout}_{unit}"] = {
                "single_us_median": 1e6 * t_single, "single_steps_mean": float(np.mean(steps)),
                "batch_10k_s_median": t_batch, "batch_ok": int(res.ok.sum()),
                "batch_steps_max": int(res.iterations.max()),
                "batch_steps_sum": int(res.iterations.sum()),
                "worst_translation_rel": err_t, "worst_rotation_rad": err_r,
            }
    return figures


def main() -> None:
    figures = run()
    lines = ["# FK on 6-6, 6-3 and 3-3 machines, in m and in mm", "",
             "Shared machine (2 cores, several jobs): times are medians of one run, noisy.", "",
             "| machine | unit | warm single [µs] | steps | batch 10k [s] | ok | steps max / sum "
             "| worst transl. / ℓ | worst rot. [rad] |", "|---|---|---|---|---|---|---|---|---|"]
    for key, f in figures.items():
        layout, unit = key.split("_")
        lines.append(f"| {layout} | {unit} | {f['single_us_median']:.1f} | {f['single_steps_mean']:.2f} | "
                     f"{f['batch_10k_s_median']:.3f} | {f['batch_ok']} | {f['batch_steps_max']} / "
                     f"{f['batch_steps_sum']} | {f['worst_translation_rel']:.1e} | "
                     f"{f['worst_rotation_rad']:.1e} |")
    path = write_results("anyhex", figures, "\n".join(lines))
    print("\n".join(lines))
    print(path)


if __name__ == "__main__":
    main()
