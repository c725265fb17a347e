"""Pose-estimator speed: one streaming step, batch throughput, memory over an hour at 1 kHz.

Run: ``python -m benchmarks.bench_pipeline [--steps 3600000] [--quick]`` (writes
benchmarks/results/pipeline.json and pipeline.md). Sections:

1. ``PoseEstimator.step`` (six strut filters, coupling, warm-started FK, TCP
   covariance): median and 99th percentile of single-step wall times over
   a replayed recording, for the full (time-varying) and the steady-state
   filter, each with the compiled step (the default,
   :mod:`hexapod.pipeline.fast_step`) and with numpy only
   (``compiled_step=False``). Goal (issue 5): median <= 50 µs.
2. ``PoseEstimator.run``: samples per second, causal and with the smoother.
3. Memory: ``--steps`` streaming steps (default 3.6 M: one hour at 1 kHz) of
   the default estimator (full filter, compiled step) on the default
   recording replayed in a loop (it starts and ends at home, at rest, so the
   loop is seamless), with the process's resident memory read every 5 % of
   the run and Python's traced allocations (tracemalloc) over the first
   100 000 steps.
"""

from __future__ import annotations

import argparse
import sys
import time
import tracemalloc
from pathlib import Path

import numpy as np

from benchmarks._results import write_results
from hexapod import Hexapod
from hexapod.pipeline import PoseEstimator
from hexapod.twin.hexapod_twin import simulate_hexapod
from hexapod.twin.randomised import told_settings
from kinematics.forward import ForwardSolver


def _rss_mb() -> float:
    """Resident set size of this process [MB] (Linux /proc; NaN elsewhere)."""
    try:
        pages = int(Path("/proc/self/statm").read_text().split()[1])
    except (OSError, IndexError, ValueError):
        return float("nan")
    import os

    return pages * os.sysconf("SC_PAGE_SIZE") / 1e6


def _step_times(estimator: PoseEstimator, rec, n: int) -> np.ndarray:  # type: ignore[no-untyped-def]
    dt = rec.dt  # a property (the median step): read once, outside the timed call
    estimator.set_dt(dt)
    times = np.empty(n)
    m = len(rec)
    for k in range(n):
        j = k % m
        t = k * dt
        start = time.perf_counter()
        estimator.step(t, rec.encoders[j], rec.accels[j])
        times[k] = time.perf_counter() - start
    return times


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=3_600_000, help="steps of the memory run")
    parser.add_argument("--quick", action="store_true", help="small sizes (a smoke test)")
    args = parser.parse_args(argv)
    steps = 20_000 if args.quick else args.steps
    hexapod = Hexapod.default()
    solver = ForwardSolver.from_model(hexapod.model, home=hexapod.geometry.home_pose)
    rec = simulate_hexapod(hexapod, "circle", seed=0, solver=solver).recording
    # A model as identification gives (the twin's true modes): the cost of a step does not
    # depend on its values; run() is then timed without identifying first.
    told = told_settings()
    figures: dict[str, object] = {"recording_samples": len(rec), "fk_compiled": solver.compiled}

    for mode in ("full", "steady"):
        for compiled, tag in ((True, ""), (False, "_numpy")):
            est = PoseEstimator(hexapod, told.with_changes(filter_mode=mode), solver=solver,
                                compiled_step=compiled)
            _step_times(est, rec, 500)  # warm caches (and compile, the first time)
            times = _step_times(est, rec, 2_000 if args.quick else 20_000) * 1e6
            figures[f"step_{mode}{tag}_median_us"] = float(np.median(times))
            figures[f"step_{mode}{tag}_p99_us"] = float(np.percentile(times, 99))
            print(f"step ({mode}{tag.replace('_', ', ')}): median {np.median(times):.1f} µs, "
                  f"p99 {np.percentile(times, 99):.1f} µs", flush=True)

    est = PoseEstimator(hexapod, told, solver=solver)
    start = time.perf_counter()
    est.run(rec)
    figures["run_causal_samples_per_s"] = len(rec) / (time.perf_counter() - start)
    start = time.perf_counter()
    est.run(rec, smooth=True)
    figures["run_smoothed_samples_per_s"] = len(rec) / (time.perf_counter() - start)
    print(f"run: {figures['run_causal_samples_per_s']:.0f} samples/s causal, "
          f"{figures['run_smoothed_samples_per_s']:.0f} with the smoother", flush=True)

    est = PoseEstimator(hexapod, told, solver=solver)
    dt = rec.dt
    est.set_dt(dt)
    m = len(rec)
    traced = min(100_000, steps // 2)
    tracemalloc.start()
    snapshots_traced = []
    rss = []
    every = max(steps // 20, 1)
    start = time.perf_counter()
    for k in range(steps):
        j = k % m
        est.step(k * dt, rec.encoders[j], rec.accels[j])
        if k < traced and k % (traced // 10) == 0:
            snapshots_traced.append((k, tracemalloc.get_traced_memory()[0] / 1e3))
        if k == traced:
            tracemalloc.stop()
        if k % every == 0 or k == steps - 1:
            rss.append((k, _rss_mb()))
    elapsed = time.perf_counter() - start
    rss_values = np.array([v for _, v in rss])
    steady_part = rss_values[len(rss_values) // 4:]  # after start-up allocations
    figures["memory"] = {
        "steps": steps,
        "simulated_hours_at_1khz": steps / 3.6e6,
        "wall_s": elapsed,
        "rss_mb": rss,
        "rss_growth_mb_after_first_quarter": float(steady_part.max() - steady_part.min()),
        "traced_kb_first_steps": snapshots_traced,
    }
    print(f"memory: {steps} steps in {elapsed:.0f} s; RSS {rss_values[0]:.1f} -> "
          f"{rss_values[-1]:.1f} MB (growth after the first quarter "
          f"{figures['memory']['rss_growth_mb_after_first_quarter']:.2f} MB)", flush=True)

    md = [
        "# Pose-estimator speed and memory", "",
        "`python -m benchmarks.bench_pipeline` on the default machine and circle recording "
        f"({len(rec)} samples); FK compiled: {solver.compiled}.", "",
        "| figure | value | goal |", "|---|---|---|",
        *(f"| step, {mode} filter{label}: median / p99 | "
          f"{figures[f'step_{mode}{tag}_median_us']:.1f} / "
          f"{figures[f'step_{mode}{tag}_p99_us']:.1f} µs | {goal} |"
          for mode in ("full", "steady")
          for tag, label, goal in (("", " (compiled, default)", "≤ 50 µs"),
                                   ("_numpy", ", numpy only", ""))),
        f"| run, causal | {figures['run_causal_samples_per_s']:.0f} samples/s | |",
        f"| run, with smoother | {figures['run_smoothed_samples_per_s']:.0f} samples/s | |",
        f"| memory run (full filter, compiled) | {steps} steps ({steps / 3.6e6:.2f} h at 1 kHz), "
        f"{elapsed:.0f} s | |",
        f"| RSS first / last | {rss_values[0]:.1f} / {rss_values[-1]:.1f} MB | flat |",
        f"| RSS growth after the first quarter | "
        f"{figures['memory']['rss_growth_mb_after_first_quarter']:.2f} MB | ~0 |",
    ]
    write_results("pipeline", figures, "\n".join(md))
    print("\n".join(md))
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
