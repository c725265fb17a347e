"""Fleet estimation: 20 recordings serially, on 2 local processes and on a 2-worker Dask cluster.

Run: ``python -m benchmarks.bench_fleet`` (writes benchmarks/results/fleet.json and
fleet.md; ``--quick`` uses 4 recordings and writes nothing). The recordings are the
twin's ``circle`` toolpath on the default machine with sensor-noise seed ``k``, written
to a temporary folder as CSV; every backend estimates them with the default job
(:func:`hexapod.fleet.estimate_file`) and the result files are compared array by array
with the serial ones. The Dask cluster is a ``LocalCluster`` of 2 worker processes with
1 thread each; its start-up is timed apart from the estimation.
"""

from __future__ import annotations

import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from benchmarks._results import write_results
from hexapod import Hexapod
from hexapod.fleet import FleetReport, cached_machine, estimate_many
from hexapod.io import read_results, write_recording
from hexapod.twin import simulate_hexapod


def cpu_pressure() -> float | None:
    """Linux PSI: % of the last 10 s in which some runnable task waited for a CPU (None: n/a)."""
    try:
        first = Path("/proc/pressure/cpu").read_text().split()
    except OSError:
        return None
    return float(first[1].split("=")[1])


def simulate(folder: Path, n: int) -> float:
    """Write ``n`` circle recordings (seeds 0..n-1) into ``folder``; return the wall time [s]."""
    hexapod = Hexapod.default()
    _, solver = cached_machine()
    t0 = time.perf_counter()
    for k in range(n):
        run = simulate_hexapod(hexapod, "circle", seed=k, solver=solver)
        write_recording(folder / f"circle_{k:02d}.csv", run.recording)
    return time.perf_counter() - t0


def arrays(folder: Path) -> dict[str, np.ndarray]:
    out = {}
    for path in sorted(folder.glob("*.csv")):
        r = read_results(path)
        out[path.name] = np.column_stack([r.t, r.poses, r.stds, r.lengths, r.flags])
    return out


def summary(report: FleetReport, reference: dict[str, np.ndarray] | None,
            out: Path) -> dict:
    walls = [f.wall_s for f in report.files]
    row = {"backend": report.backend, "wall_s": report.wall_s, "files": len(report.files),
           "failed": len(report.failed), "samples": report.samples,
           "per_file_median_s": float(np.median(walls)), "per_file_max_s": float(max(walls))}
    if reference is not None:
        got = arrays(out)
        row["identical_to_serial"] = bool(got.keys() == reference.keys() and all(
            np.array_equal(got[k], reference[k], equal_nan=True) for k in reference))
    return row


def main(argv: list[str]) -> None:
    quick = "--quick" in argv
    n = 4 if quick else 20
    from distributed import Client, LocalCluster

    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        (root / "in").mkdir()
        figures: dict = {"load_average_1min_at_start": os.getloadavg()[0],
                         "cpu_pressure_pct_at_start": cpu_pressure(), "recordings": n,
                         "simulate_s": simulate(root / "in", n)}
        serial = estimate_many(root / "in", root / "serial", processes=1, progress=False)
        reference = arrays(root / "serial")
        rows = [summary(serial, None, root / "serial")]
        pool = estimate_many(root / "in", root / "pool", processes=2, progress=False)
        rows.append(summary(pool, reference, root / "pool"))
        t0 = time.perf_counter()
        with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                          dashboard_address=None) as cluster, Client(cluster) as client:
            figures["dask_cluster_start_s"] = time.perf_counter() - t0
            dask = estimate_many(root / "in", root / "dask", client=client, progress=False)
        rows.append(summary(dask, reference, root / "dask"))
    figures["runs"] = rows
    for row in rows:
        row["speedup_vs_serial"] = rows[0]["wall_s"] / row["wall_s"]
    md = markdown(figures)
    if not quick:
        write_results("fleet", figures, md)
    print(md)


def markdown(f: dict) -> str:
    lines = [
        "# Fleet estimation benchmark",
        "",
        f"{f['recordings']} recordings of the twin's circle toolpath (default machine, "
        f"{f['runs'][0]['samples'] // f['recordings']:,} samples each, CSV), default job "
        "(causal estimate, result CSV). This 2-core machine is shared (1-min load average "
        f"{f['load_average_1min_at_start']:.1f} at the start), so wall times vary by up to 2×; "
        "the Dask cluster is a LocalCluster of 2 worker processes × 1 thread, its start-up "
        f"({f['dask_cluster_start_s']:.1f} s) not included. Simulating the recordings took "
        f"{f['simulate_s']:.0f} s.",
        "",
        f"CPU pressure at the start: {f['cpu_pressure_pct_at_start']} % of the time some task "
        "waited for a CPU. Near 100 % the cores are saturated by other work and this "
        "benchmark's processes share one slice of them, so the parallel rows show their "
        "overhead rather than a speed-up; what they do show is the last column.",
        "",
        "| backend | wall [s] | speed-up | per file, median / max [s] | failed | "
        "results identical to serial |",
        "|---|---:|---:|---:|---:|---|",
    ]
    for r in f["runs"]:
        same = {True: "yes (all arrays equal)", False: "NO", None: "(reference)"}[
            r.get("identical_to_serial")]
        lines.append(f"| {r['backend']} | {r['wall_s']:.1f} | {r['speedup_vs_serial']:.2f}× | "
                     f"{r['per_file_median_s']:.2f} / {r['per_file_max_s']:.2f} | "
                     f"{r['failed']} | {same} |")
    return "\n".join(lines)


if __name__ == "__main__":
    main(sys.argv[1:])
