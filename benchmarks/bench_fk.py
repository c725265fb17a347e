"""Forward kinematics: speed vs SciPy, batch throughput, assembly modes, covariance validation.

Run: ``python -m benchmarks.bench_fk`` (writes benchmarks/results/fk.json and fk.md;
``--quick`` uses smaller sizes). Sections:

1. Single warm-started solve along a 1 kHz trajectory on the default machine (median µs),
   and SciPy ``fsolve`` / ``least_squares`` on the same residual, same warm starts.
2. Batch: poses/s for 100 000 random workspace poses started from home.
3. ``solve_all`` on Dietmaier's 40-real-solution platform (default early-exit search over 20
   seeds, and the earlier fixed-count random search), and its completeness on 20 random
   general platforms against the earlier 20 000-start search.
4. Covariance: linear vs Monte Carlo (10⁵ samples) vs unscented over the workspace grid
   (2⁶ corners + home), JCGM 101 verdict, and a torsion sweep towards the singularity.
"""

from __future__ import annotations

import os
import sys
import time
import warnings

import casadi as ca
import numpy as np
import pinocchio as pin
from scipy.optimize import fsolve, least_squares
from scipy.spatial.transform import Rotation

from benchmarks._results import median_seconds, write_results
from hexapod import Hexapod
from hexapod.workspace import DEFAULT_WORKSPACE
from kinematics import casadi_se3 as cse3
from kinematics.assembly import DEDUPE_TOL, solve_all
from kinematics.covariance import propagate_pose_covariance, validate_linear_law
from kinematics.errors import KinematicsError
from kinematics.forward import ForwardSolver
from kinematics.inverse import strut_lengths
from kinematics.model_anchors import minimal_model

DIETMAIER_BASE = np.array([
    [0.0, 0.0, 0.0], [1.107915, 0.0, 0.0], [0.549094, 0.756063, 0.0],
    [0.735077, -0.223935, 0.525991], [0.514188, -0.526063, -0.368418],
    [0.590473, 0.094733, -0.205018],
])
DIETMAIER_PLATFORM = np.array([
    [0.0, 0.0, 0.0], [0.542805, 0.0, 0.0], [0.956919, -0.528915, 0.0],
    [0.665885, -0.353482, 1.402538], [0.478359, 1.158742, 0.107672],
    [-0.137087, -0.235121, 0.353913],
])
DIETMAIER_LENGTHS = np.array([1.0, 0.645275, 1.086284, 1.503439, 1.281933, 0.771071])


def trajectory(geometry, n: int) -> np.ndarray:
    """A smooth 6-axis Lissajous path through the workspace, ``n`` samples over 2 s (1 kHz)."""
    t = np.linspace(0.0, 2.0, n)
    f = np.array([0.5, 0.7, 0.3, 0.6, 0.4, 0.8])
    offsets = 0.9 * np.sin(2 * np.pi * f * t[:, None] + np.arange(6))
    return DEFAULT_WORKSPACE.poses_from_offsets(geometry, offsets)


def scipy_residual(a: np.ndarray, b: np.ndarray):
    """The same closure residual as the CasADi solver, in NumPy: T = T0 · (v, exp ω)."""
    def residual(xi: np.ndarray, L: np.ndarray, R0: np.ndarray, p0: np.ndarray) -> np.ndarray:
        R = R0 @ Rotation.from_rotvec(xi[3:]).as_matrix()
        p = p0 + R0 @ xi[:3]
        return np.linalg.norm(p + b @ R.T - a, axis=1) - L
    return residual


def casadi_rootfinder(solver: ForwardSolver):
    """CasADi's own ``rootfinder("newton")`` on the same residual (interpreted), buffer-called."""
    xi, x0, L = ca.SX.sym("xi", 6), ca.SX.sym("x0", 7), ca.SX.sym("L", 6)
    x = cse3.integrate(x0, xi)
    a, b = solver.anchors.base_anchors, solver.anchors.platform_anchors
    r = ca.vertcat(*[ca.norm_2(cse3.act(x, ca.DM(b[i])) - ca.DM(a[i])) - L[i] for i in range(6)])
    rf = ca.rootfinder("rf", "newton", ca.Function("g", [xi, ca.vertcat(x0, L)], [r]),
                       {"abstol": 1e-12, "error_on_fail": False})
    step = ca.Function("step", [x0, xi], [x])
    arrays = {"xi0": np.zeros(6), "par": np.zeros(13), "out": np.zeros(6)}
    buf, ev = rf.buffer()
    buf.set_arg(0, memoryview(arrays["xi0"]))
    buf.set_arg(1, memoryview(arrays["par"]))
    buf.set_res(0, memoryview(arrays["out"]))
    arrays["keepalive"] = (rf, buf)  # ev() dereferences both; they must outlive it
    return ev, arrays, step


def bench_single(solver: ForwardSolver, geometry, n: int) -> dict:
    poses = trajectory(geometry, n)
    lengths = strut_lengths(geometry.base_anchors, geometry.platform_anchors, poses)
    a, b = geometry.base_anchors, geometry.platform_anchors
    out: dict = {}
    # ours: warm start from the previous solution
    solver.reset(poses[0])
    per_call, iters, err = [], [], 0.0
    for x, L in zip(poses, lengths, strict=True):
        t0 = time.perf_counter()
        res = solver.solve(L)
        per_call.append(time.perf_counter() - t0)
        iters.append(res.iterations)
        err = max(err, float(np.abs(pin.SE3ToXYZQUAT(res.pose)[:3] - x[:3]).max()))
    out["casadi_warm_median_us"] = 1e6 * float(np.median(per_call))
    out["casadi_warm_mean_iterations"] = float(np.mean(iters))
    out["casadi_warm_max_position_error_m"] = err
    # cold start from home on random workspace poses
    rnd = DEFAULT_WORKSPACE.sample(geometry, n, np.random.default_rng(1))
    rnd_L = strut_lengths(a, b, rnd)
    cold = []
    for L in rnd_L:
        t0 = time.perf_counter()
        solver.solve(L, guess=geometry.home_pose)
        cold.append(time.perf_counter() - t0)
    out["casadi_cold_from_home_median_us"] = 1e6 * float(np.median(cold))
    # CasADi rootfinder, same warm starts (the pose update outside the timed call)
    ev, arrays, step = casadi_rootfinder(solver)
    x_prev, per_call = poses[0].copy(), []
    for L in lengths:
        arrays["par"][:7], arrays["par"][7:] = x_prev, L
        t0 = time.perf_counter()
        ev()
        per_call.append(time.perf_counter() - t0)
        x_prev = np.asarray(step(x_prev, arrays["out"])).ravel()
    out["casadi_rootfinder_interpreted_median_us"] = 1e6 * float(np.median(per_call))
    # SciPy on the same residual, same warm starts
    residual = scipy_residual(a, b)
    for name in ("fsolve", "least_squares"):
        x_prev = poses[0].copy()
        per_call, err = [], 0.0
        for x, L in zip(poses, lengths, strict=True):
            R0 = Rotation.from_quat(x_prev[3:]).as_matrix()
            p0 = x_prev[:3]
            t0 = time.perf_counter()
            if name == "fsolve":
                with warnings.catch_warnings():  # "not making good progress" at the xtol floor
                    warnings.simplefilter("ignore", RuntimeWarning)
                    xi = fsolve(residual, np.zeros(6), args=(L, R0, p0), xtol=1e-13)
            else:
                xi = least_squares(residual, np.zeros(6), args=(L, R0, p0), method="lm",
                                   xtol=1e-15, ftol=1e-15, gtol=1e-15).x
            per_call.append(time.perf_counter() - t0)
            R = R0 @ Rotation.from_rotvec(xi[3:]).as_matrix()
            x_prev = np.r_[p0 + R0 @ xi[:3], Rotation.from_matrix(R).as_quat()]
            err = max(err, float(np.abs(x_prev[:3] - x[:3]).max()))
        out[f"scipy_{name}_median_us"] = 1e6 * float(np.median(per_call))
        out[f"scipy_{name}_max_position_error_m"] = err
        out[f"speedup_vs_{name}"] = out[f"scipy_{name}_median_us"] / out["casadi_warm_median_us"]
    return out


def bench_batch(solver: ForwardSolver, geometry, n: int) -> dict:
    poses = DEFAULT_WORKSPACE.sample(geometry, n, np.random.default_rng(2))
    L = strut_lengths(geometry.base_anchors, geometry.platform_anchors, poses)
    solver.solve_batch(L[:10])
    res = solver.solve_batch(L)
    times = []
    for _ in range(7):
        t0 = time.perf_counter()
        solver.solve_batch(L)
        times.append(time.perf_counter() - t0)
    t, t_best = float(np.median(times)), float(np.min(times))
    one = ForwardSolver(solver.anchors, home=geometry.home_pose, n_threads=1)
    one.solve_batch(L)
    t_one = median_seconds(lambda: one.solve_batch(L), repeats=5)
    interp = ForwardSolver(solver.anchors, home=geometry.home_pose, compile=False)
    m = min(n, 10_000)
    interp.solve_batch(L[:m])
    t_interp = median_seconds(lambda: interp.solve_batch(L[:m]), repeats=3)
    return {
        "batch_size": n,
        "batch_poses_per_s": n / t,
        "batch_poses_per_s_best_of_7": n / t_best,
        "batch_poses_per_s_one_thread": n / t_one,
        "threads": os.cpu_count(),
        "batch_all_ok": bool(res.ok.all()),
        "batch_max_iterations": int(res.iterations.max()),
        "batch_compiled": solver.compiled,
        "batch_interpreted_poses_per_s": m / t_interp,
    }


def random_platform(rng: np.random.Generator):
    """Random base (2 m box) and platform (1.2 m box), lengths of a random pose above the base."""
    base, plat = rng.uniform(-1.0, 1.0, (6, 3)), rng.uniform(-0.6, 0.6, (6, 3))
    x = np.r_[rng.uniform(-0.3, 0.3, 2), rng.uniform(0.8, 1.4),
              Rotation.random(random_state=rng).as_quat()]
    return base, plat, strut_lengths(base, plat, x)


def _lost(reference: np.ndarray, found: np.ndarray) -> int:
    """Modes of ``reference`` (k, 7) with no pose of ``found`` within DEDUPE_TOL."""
    lost = 0
    for x in reference:
        dq = np.minimum(np.abs(found[:, 3:] - x[3:]).max(axis=1),
                        np.abs(found[:, 3:] + x[3:]).max(axis=1))
        lost += int((np.abs(found[:, :3] - x[:3]).max(axis=1) + dq).min() >= DEDUPE_TOL)
    return lost


def bench_assembly(quick: bool) -> dict:
    solver = ForwardSolver.from_model(minimal_model(DIETMAIER_BASE, DIETMAIER_PLATFORM, 0.0, 10.0))
    out: dict = {"published_real_solutions": 40}
    solve_all(solver, DIETMAIER_LENGTHS, n_starts=100)
    counts, times, starts = [], [], []
    for seed in range(20):
        t0 = time.perf_counter()
        modes = solve_all(solver, DIETMAIER_LENGTHS, seed=seed)
        times.append(time.perf_counter() - t0)
        counts.append(modes.count)
        starts.append(modes.n_starts)
    out["early_exit"] = {"modes_found_per_seed": counts, "median_time_s": float(np.median(times)),
                         "max_time_s": float(np.max(times)),
                         "median_starts": float(np.median(starts)), "max_starts": int(max(starts))}
    for n in (5000, 20_000):  # the earlier search: independent random starts, one batch
        counts, times = [], []
        for seed in range(5):
            t0 = time.perf_counter()
            modes = solve_all(solver, DIETMAIER_LENGTHS, n_starts=n, seed=seed,
                              early_exit=False, sampler="random")
            times.append(time.perf_counter() - t0)
            counts.append(modes.count)
        out[f"random_n_starts_{n}"] = {"modes_found_per_seed": counts,
                                       "median_time_s": float(np.median(times))}
    rng = np.random.default_rng(2024)  # the platforms of tests/kinematics/test_assembly.py
    table = []
    for k in range(5 if quick else 20):
        base, plat, L = random_platform(rng)
        s = ForwardSolver.from_model(minimal_model(base, plat, 0.0, 10.0))
        t0 = time.perf_counter()
        ref = solve_all(s, L, n_starts=20_000, early_exit=False, sampler="random")
        t_ref = time.perf_counter() - t0
        lost, times, starts = [], [], []
        for seed in range(5):
            t0 = time.perf_counter()
            modes = solve_all(s, L, seed=seed)
            times.append(time.perf_counter() - t0)
            lost.append(_lost(ref.poses, modes.poses))
            starts.append(modes.n_starts)
        table.append({"platform": k, "reference_modes": ref.count,
                      "reference_min_hits_of_20000": int(ref.hits.min()),
                      "reference_time_s": t_ref, "lost_per_seed": lost,
                      "median_time_s": float(np.median(times)),
                      "median_starts": float(np.median(starts))})
    out["random_platforms"] = table
    return out


def bench_covariance(solver: ForwardSolver, geometry, n_samples: int, quick: bool) -> dict:
    rng = np.random.default_rng(3)
    M = rng.normal(size=(6, 6))
    C = M @ M.T
    d = np.sqrt(np.diag(C))
    P_L = C / np.outer(d, d) * np.outer(np.full(6, 10e-6), np.full(6, 10e-6))
    grid = DEFAULT_WORKSPACE.grid(geometry, 2)
    points = np.vstack([geometry.home_pose, grid[:: 8 if quick else 1]])
    worst = {"montecarlo": 0.0, "unscented": 0.0}
    validated = {1: 0, 2: 0}
    sufficient = {1: 0, 2: 0}
    for i, x in enumerate(points):
        L = strut_lengths(geometry.base_anchors, geometry.platform_anchors, x)
        lin = propagate_pose_covariance(solver, L, P_L, pose=x)
        for method in worst:
            est = propagate_pose_covariance(solver, L, P_L, pose=x, method=method,
                                            n_samples=n_samples, seed=i)
            worst[method] = max(worst[method], float(np.abs(est.std / lin.std - 1).max()))
        for n_dig in (1, 2):
            v = validate_linear_law(solver, L, P_L, n_samples=n_samples, seed=100 + i,
                                    n_dig=n_dig, pose=x)
            validated[n_dig] += v.validated
            sufficient[n_dig] += v.mc_sufficient
    out = {
        "sigma_lengths_m": 10e-6,
        "grid_points": len(points),
        "n_samples": n_samples,
        "max_rel_std_diff_montecarlo": worst["montecarlo"],
        "max_rel_std_diff_unscented": worst["unscented"],
        "jcgm101_validated_points_ndig1": validated[1],
        "jcgm101_validated_points_ndig2": validated[2],
        "jcgm101_mc_sufficient_points_ndig1": sufficient[1],
        "jcgm101_mc_sufficient_points_ndig2": sufficient[2],
    }
    # torsion about the vertical axis: the default layout is singular at 90°
    sweep = []
    P_iso = np.eye(6) * (10e-6) ** 2
    for dd in (10.0, 3.0, 1.0, 0.5, 0.3, 0.1):
        ang = np.radians(90.0 - dd)
        x = np.r_[0.0, 0.0, 1.0, 0.0, 0.0, np.sin(ang / 2), np.cos(ang / 2)]
        L = strut_lengths(geometry.base_anchors, geometry.platform_anchors, x)
        row: dict = {"deg_from_singular": dd}
        try:
            res = solver.solve(L, guess=x)
            row["condition_kappa_F"] = res.condition
            lin = propagate_pose_covariance(solver, L, P_iso, pose=x)
            for method in ("montecarlo", "unscented"):
                est = propagate_pose_covariance(solver, L, P_iso, pose=x, method=method,
                                                n_samples=n_samples)
                row[f"max_rel_std_diff_{method}"] = float(np.abs(est.std / lin.std - 1).max())
            v = validate_linear_law(solver, L, P_iso, n_samples=n_samples, pose=x)
            row["jcgm101_validated_ndig1"] = v.validated
        except KinematicsError as exc:
            row["reported"] = str(exc)
        sweep.append(row)
    out["torsion_sweep"] = sweep
    return out


def markdown(f: dict) -> str:
    s, b, a, c = f["single"], f["batch"], f["assembly"], f["covariance"]
    lines = [
        "# Forward kinematics benchmark",
        "",
        "Default machine, one process; this 2-core machine is shared (1-min load average "
        f"{f['load_average_1min_at_start']:.1f} at the start), so figures vary by up to 2×.",
        "",
        "| figure | value |",
        "|---|---:|",
        f"| single warm-started solve, median | {s['casadi_warm_median_us']:.1f} µs "
        f"({s['casadi_warm_mean_iterations']:.2f} Newton steps) |",
        f"| single solve from home, median | {s['casadi_cold_from_home_median_us']:.1f} µs |",
        f"| CasADi rootfinder('newton'), interpreted, same starts | "
        f"{s['casadi_rootfinder_interpreted_median_us']:.1f} µs |",
        f"| SciPy fsolve, same problem, median | {s['scipy_fsolve_median_us']:.0f} µs |",
        f"| SciPy least_squares (LM), median | {s['scipy_least_squares_median_us']:.0f} µs |",
        f"| speed-up vs fsolve / least_squares | {s['speedup_vs_fsolve']:.0f}× / "
        f"{s['speedup_vs_least_squares']:.0f}× (goal ≥ 30×) |",
        f"| batch ({b['batch_size']:,} poses from home, compiled={b['batch_compiled']}) | "
        f"{b['batch_poses_per_s']:,.0f} poses/s median, {b['batch_poses_per_s_best_of_7']:,.0f} "
        f"best of 7 (goal ≥ 500,000; {b['threads']} threads) |",
        f"| batch, one thread | {b['batch_poses_per_s_one_thread']:,.0f} poses/s |",
        f"| batch, interpreted fallback | {b['batch_interpreted_poses_per_s']:,.0f} poses/s |",
    ]
    e = a["early_exit"]
    lines.append(f"| solve_all Dietmaier, default (Sobol rounds, early exit), 20 seeds | modes "
                 f"{e['modes_found_per_seed']} (published 40); median {1e3 * e['median_time_s']:.0f}"
                 f" ms (goal ≤ 50 ms), max {1e3 * e['max_time_s']:.0f} ms; median "
                 f"{e['median_starts']:.0f} starts, max {e['max_starts']} |")
    for key, val in a.items():
        if key.startswith("random_n_starts_"):
            lines.append(f"| solve_all Dietmaier, earlier search ({key[16:]} random starts) | "
                         f"modes {val['modes_found_per_seed']}, {1e3 * val['median_time_s']:.0f} ms"
                         f" median |")
    lines += [
        "",
        "## solve_all completeness on random general platforms",
        "",
        "Base anchors uniform in a 2 m box, platform anchors in a 1.2 m box, lengths of a "
        "random pose; reference: the earlier search (20 000 random starts); default search "
        "with seeds 0–4. Lost = reference modes the default search did not find.",
        "",
        "| platform | reference modes | smallest basin (hits of 20 000) | lost per seed | "
        "median starts | median time | reference time |",
        "|---:|---:|---:|---|---:|---:|---:|",
    ]
    for r in a["random_platforms"]:
        lines.append(f"| {r['platform']} | {r['reference_modes']} | "
                     f"{r['reference_min_hits_of_20000']} | {r['lost_per_seed']} | "
                     f"{r['median_starts']:.0f} | {1e3 * r['median_time_s']:.0f} ms | "
                     f"{1e3 * r['reference_time_s']:.0f} ms |")
    lines += [
        "",
        f"## Covariance (σ_L = 10 µm, correlated; {c['grid_points']} workspace points, "
        f"{c['n_samples']:,} MC samples)",
        "",
        f"- max |σ_MC/σ_lin − 1| = {100 * c['max_rel_std_diff_montecarlo']:.2f} %, "
        f"max |σ_UT/σ_lin − 1| = {c['max_rel_std_diff_unscented']:.1e} (bound 5 %)",
        f"- JCGM 101 (95 % endpoints): validated at {c['jcgm101_validated_points_ndig1']}/"
        f"{c['grid_points']} points with δ from 1 significant digit "
        f"(MC sufficient at {c['jcgm101_mc_sufficient_points_ndig1']}), "
        f"{c['jcgm101_validated_points_ndig2']}/{c['grid_points']} with 2 digits "
        f"(MC sufficient at {c['jcgm101_mc_sufficient_points_ndig2']})",
        "",
        "Torsion about z towards the singularity at 90° (σ_L = 10 µm, isotropic):",
        "",
        "| ° from singular | κ_F | MC vs linear | UT vs linear | JCGM 101 (1 digit) |",
        "|---:|---:|---:|---:|---|",
    ]
    for row in c["torsion_sweep"]:
        if "reported" in row:
            lines.append(f"| {row['deg_from_singular']} | – | – | – | reported: "
                         f"{row['reported'][:90]}… |")
        else:
            lines.append(
                f"| {row['deg_from_singular']} | {row['condition_kappa_F']:.3g} | "
                f"{100 * row['max_rel_std_diff_montecarlo']:.2f} % | "
                f"{100 * row['max_rel_std_diff_unscented']:.3f} % | "
                f"{'validated' if row['jcgm101_validated_ndig1'] else 'NOT validated'} |")
    return "\n".join(lines)


def main(argv: list[str]) -> None:
    quick = "--quick" in argv
    hexapod = Hexapod.default()
    g = hexapod.geometry
    solver = ForwardSolver.from_model(hexapod.model, home=g.home_pose)
    figures = {
        "load_average_1min_at_start": os.getloadavg()[0],
        "single": bench_single(solver, g, 500 if quick else 2000),
        "batch": bench_batch(solver, g, 20_000 if quick else 100_000),
        "assembly": bench_assembly(quick),
        "covariance": bench_covariance(solver, g, 20_000 if quick else 100_000, quick),
    }
    md = markdown(figures)
    if not quick:
        write_results("fk", figures, md)
    print(md)


if __name__ == "__main__":
    main(sys.argv[1:])
