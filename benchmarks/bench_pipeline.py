"""Pose-estimator speed: one streaming step, the batch scan, and an hour at 1 kHz end to end.

Run: ``python -m benchmarks.bench_pipeline [--hours 1.0] [--quick]`` (writes
benchmarks/results/pipeline.json and pipeline.md). Sections, all in one run:

1. ``PoseEstimator.step`` (six strut filters, coupling, warm-started FK, TCP
   covariance): median and 99th percentile of single-step wall times over a
   replayed recording, full and steady filter, compiled (the default) and
   numpy only. Goal (issue 14): median <= 10 µs.
2. Batch, on the circle recording (5.2 s) and on it looped to a minute (medians of passes): the
   causal pass alone (the compiled scan; goal >= 100 000 samples/s), the
   smoother alone, ``run`` causal and smoothed end to end (the sensor-fault
   pre-pass included; goal smoothed >= 50 000 samples/s), and beside them the
   streaming loop over ``step``. The model is given (the twin's true modes),
   so nothing is identified.
3. ``hexapod estimate`` of the circle recording looped to ``--hours`` hours at
   1 kHz (written as a CSV first), in a fresh process: wall time, peak
   resident memory (the child's ``ru_maxrss``), the input and output sizes.
   Identification included (on the most excited minute); no reference, so the
   estimate streams to its file chunk by chunk.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from benchmarks._results import write_results
from hexapod import Hexapod
from hexapod.io import write_recording
from hexapod.io.recording import Recording
from hexapod.pipeline import PoseEstimator
from hexapod.pipeline.causal import causal_pass
from hexapod.pipeline.edge import recording_samples
from hexapod.twin.hexapod_twin import simulate_hexapod
from hexapod.twin.randomised import told_settings
from kinematics.forward import ForwardSolver


def _step_times(estimator: PoseEstimator, rec: Recording, n: int) -> np.ndarray:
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


def looped(rec: Recording, samples: int) -> Recording:
    """``rec`` (which starts and ends at rest at home) repeated to ``samples`` rows."""
    pick = np.arange(samples) % len(rec)
    return Recording(t=rec.t[0] + np.arange(samples) * rec.dt, encoders=rec.encoders[pick],
                     accels=rec.accels[pick],
                     temperatures=None if rec.temperatures is None else rec.temperatures[pick],
                     source=f"{rec.source} looped")


def _rate(n: int, fn) -> float:  # type: ignore[no-untyped-def]
    start = time.perf_counter()
    fn()
    return n / (time.perf_counter() - start)


def _median_rate(n: int, fn, repeats: int) -> float:  # type: ignore[no-untyped-def]
    return float(np.median([_rate(n, fn) for _ in range(repeats)]))


def batch_figures(hexapod: Hexapod, solver: ForwardSolver, rec: Recording, tag: str,
                  repeats: int) -> dict[str, float]:
    """Samples per second of the batch stages on ``rec``: medians of ``repeats`` passes."""
    told = told_settings()
    est = PoseEstimator(hexapod, told, solver=solver)
    est.run(rec.slice(0, 2000))  # build and load the compiled code
    n = len(rec)
    est.set_dt(rec.dt)
    samples = recording_samples(est, rec)
    out: dict[str, float] = {}
    out["scan"] = _median_rate(n, lambda: causal_pass(est, samples), repeats)
    out["scan_with_history"] = _median_rate(n, lambda: causal_pass(est, samples, history=True),
                                            repeats)
    out["run_causal"] = _median_rate(n, lambda: est.run(rec), repeats)
    out["run_smoothed"] = _median_rate(n, lambda: est.run(rec, smooth=True), repeats)
    stream = PoseEstimator(hexapod, told, solver=solver)
    stream.set_dt(rec.dt)
    edge = recording_samples(stream, rec)

    def loop() -> None:
        stream.reset()
        for k in range(n):
            stream.step_sample(edge.sample(k))

    out["streaming_loop"] = _median_rate(n, loop, 3)
    print(f"batch ({tag}, {n} samples): " + ", ".join(f"{k} {v:.0f}/s" for k, v in out.items()),
          flush=True)
    return out


#: Runs ``hexapod`` and reports the process's own peak resident memory [kB] on stderr.
_PEAK_RSS_RUNNER = """
import resource, runpy, sys
sys.argv = ["hexapod", *sys.argv[1:]]
try:
    runpy.run_module("hexapod", run_name="__main__")
finally:
    print("PEAK_RSS_KB", resource.getrusage(resource.RUSAGE_SELF).ru_maxrss, file=sys.stderr)
"""


def _estimate(src: Path, out: Path) -> tuple[float, float, str]:
    """``hexapod estimate src --out out`` in a fresh process: wall [s], peak RSS [MB], stdout."""
    start = time.perf_counter()
    proc = subprocess.run([sys.executable, "-c", _PEAK_RSS_RUNNER, "estimate", str(src),
                           "--out", str(out)], capture_output=True, text=True, check=False)
    wall = time.perf_counter() - start
    if proc.returncode != 0:
        raise RuntimeError(f"hexapod estimate failed ({proc.returncode}): {proc.stderr[-2000:]}")
    peak = [line for line in proc.stderr.splitlines() if line.startswith("PEAK_RSS_KB")]
    return wall, float(peak[-1].split()[1]) / 1024.0, proc.stdout


def end_to_end(rec: Recording, hours: float, folder: Path) -> dict[str, float]:
    """``hexapod estimate`` of ``rec`` looped to ``hours`` h, in fresh processes (CSV and npz out)."""
    n = round(hours * 3.6e6)
    src = folder / "hour.csv"
    start = time.perf_counter()
    write_recording(src, looped(rec, n))
    figures = {"samples": n, "hours": n / 3.6e6, "input_write_s": time.perf_counter() - start,
               "input_mb": src.stat().st_size / 1e6,
               "in_memory_inputs_mb": n * (1 + 6 + 6 + 6) * 8 / 1e6,
               "in_memory_outputs_mb": n * (7 + 36 + 7 + 6 + 6 + 6 + 1) * 8 / 1e6}
    for suffix in ("csv", "npz"):
        out = folder / f"poses.{suffix}"
        wall, peak, stdout = _estimate(src, out)
        figures.update({f"{suffix}_wall_s": wall, f"{suffix}_samples_per_s": n / wall,
                        f"{suffix}_peak_rss_mb": peak, f"{suffix}_output_mb": out.stat().st_size / 1e6})
        print(f"end to end, {suffix} out: {n} samples in {wall:.0f} s ({n / wall:.0f}/s), "
              f"peak RSS {peak:.0f} MB; output {out.stat().st_size / 1e6:.0f} MB", flush=True)
        print(stdout[-600:], flush=True)
        out.unlink()
    return figures


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--hours", type=float, default=1.0, help="length of the end-to-end run")
    parser.add_argument("--quick", action="store_true", help="small sizes (a smoke test)")
    args = parser.parse_args(argv)
    hours = 0.01 if args.quick else args.hours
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

    figures["batch_circle"] = batch_figures(hexapod, solver, rec, "circle", 1 if args.quick else 9)
    minute = looped(rec, 6_000 if args.quick else 60_000)
    figures["batch_minute"] = batch_figures(hexapod, solver, minute, "a minute",
                                            1 if args.quick else 5)
    with tempfile.TemporaryDirectory() as tmp:
        figures["end_to_end"] = end_to_end(rec, hours, Path(tmp))

    def row(key: str, label: str, goal: str = "") -> str:
        a, b = figures["batch_circle"][key], figures["batch_minute"][key]  # type: ignore[index]
        return f"| {label} | {a:,.0f} | {b:,.0f} | {goal} |"

    e = figures["end_to_end"]
    md = [
        "# Pose-estimator speed and memory", "",
        "`python -m benchmarks.bench_pipeline` on the default machine, one run "
        f"({time.strftime('%Y-%m-%d')}); FK compiled: {solver.compiled}. Batch rates are medians "
        "of 9 passes (the circle) and 5 (the minute; the streaming loop 3), in samples per second; "
        "the machine is shared.", "",
        "| streaming step | median | p99 | goal |", "|---|---|---|---|",
        *(f"| {mode} filter{label} | {figures[f'step_{mode}{tag}_median_us']:.1f} µs | "
          f"{figures[f'step_{mode}{tag}_p99_us']:.1f} µs | {goal} |"
          for mode in ("full", "steady")
          for tag, label, goal in (("", ", compiled (default)", "≤ 10 µs"),
                                   ("_numpy", ", numpy only", ""))),
        "",
        f"| batch [samples/s] | circle ({len(rec)} samples) | circle looped to a minute | goal |",
        "|---|---|---|---|",
        row("scan", "causal pass (compiled scan)", "≥ 100 000"),
        row("scan_with_history", "causal pass keeping the smoother's history"),
        row("run_causal", "`run`, causal (fault pre-pass included)"),
        row("run_smoothed", "`run`, smoothed (fault pre-pass included)", "≥ 50 000"),
        row("streaming_loop", "streaming loop over `step_sample`"),
        "",
        f"`hexapod estimate` of the circle looped to {e['hours']:.2f} h at 1 kHz "  # type: ignore[index]
        f"({e['samples']:,} samples, a {e['input_mb']:.0f} MB CSV; identification on its most "  # type: ignore[index]
        "excited minute from a rest; no reference), each in a fresh process:", "",
        "| output | wall | samples/s | peak RSS | output size |", "|---|---|---|---|---|",
        *(f"| `.{x}` ({how}) | {e[f'{x}_wall_s']:.0f} s | {e[f'{x}_samples_per_s']:,.0f} | "  # type: ignore[index]
          f"{e[f'{x}_peak_rss_mb']:.0f} MB | {e[f'{x}_output_mb']:.0f} MB |"  # type: ignore[index]
          for x, how in (("csv", "written chunk by chunk: the output never in memory"),
                         ("npz", "joined in memory, written at the end"))),
        "",
        f"For scale: the inputs held in memory are {e['in_memory_inputs_mb']:.0f} MB, the "  # type: ignore[index]
        f"outputs {e['in_memory_outputs_mb']:.0f} MB.",  # type: ignore[index]
    ]
    write_results("pipeline", figures, "\n".join(md))
    print("\n".join(md))
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
