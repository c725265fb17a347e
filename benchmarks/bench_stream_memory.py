"""Streaming memory: an hour at 1 kHz through ``PoseEstimator.step``, resident memory flat.

Run: ``python -m benchmarks.bench_stream_memory [--steps 3600000]`` (writes
benchmarks/results/stream_memory.json and .md). The default estimator (full
filter, compiled step) on the circle recording replayed in a loop (it starts
and ends at rest at home, so the loop is seamless), the process's resident
memory read every 5 % of the run.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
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
    return pages * os.sysconf("SC_PAGE_SIZE") / 1e6


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=3_600_000, help="streaming steps")
    args = parser.parse_args(argv)
    hexapod = Hexapod.default()
    solver = ForwardSolver.from_model(hexapod.model, home=hexapod.geometry.home_pose)
    rec = simulate_hexapod(hexapod, "circle", seed=0, solver=solver).recording
    est = PoseEstimator(hexapod, told_settings(), solver=solver)
    dt = rec.dt
    est.set_dt(dt)
    m, steps = len(rec), args.steps
    every = max(steps // 20, 1)
    rss = []
    start = time.perf_counter()
    for k in range(steps):
        j = k % m
        est.step(k * dt, rec.encoders[j], rec.accels[j])
        if k % every == 0 or k == steps - 1:
            rss.append((k, _rss_mb()))
    elapsed = time.perf_counter() - start
    values = np.array([v for _, v in rss])
    growth = float(values[len(values) // 4:].max() - values[len(values) // 4:].min())
    figures = {"steps": steps, "hours_at_1khz": steps / 3.6e6, "wall_s": elapsed,
               "median_step_us": elapsed / steps * 1e6, "rss_mb": rss,
               "rss_growth_mb_after_first_quarter": growth}
    md = ["# Streaming memory", "",
          f"`python -m benchmarks.bench_stream_memory --steps {steps}`: {steps:,} steps "
          f"({steps / 3.6e6:.2f} h at 1 kHz) of the default estimator in {elapsed:.0f} s "
          f"({elapsed / steps * 1e6:.1f} µs a step on average); resident memory "
          f"{values[0]:.1f} MB after the first step, {values[-1]:.1f} MB after the last, growth after "
          f"the first quarter {growth:.2f} MB."]
    write_results("stream_memory", figures, "\n".join(md))
    print("\n".join(md))
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
