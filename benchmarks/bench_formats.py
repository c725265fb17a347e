"""Recording formats: the same recording from CSV, npz, Parquet, TDMS, MDF4 and HDF5 gives the
same estimate, and how long each takes to read an hour at 1 kHz.

1. The default circle recording (twin, seed 0) written in each format under a DAQ's channel
   names, with each channel's unit in the format's metadata (``tests/daq_files.py``), read
   through its channel map and estimated (``hexapod.pipeline.service.estimate_file``,
   ``identify=False``: the reading is what is compared); every result is compared to the CSV
   path's, bit for bit.
2. That recording looped to ``--hours`` h at 1 kHz (3.6 M rows, 13 columns), written in each
   format, and ``hexapod.io.read_recording`` of it timed (median of ``--repeats``).

Run: ``python -m benchmarks.bench_formats [--hours 1.0] [--repeats 3] [--quick]`` (writes
benchmarks/results/formats.json and formats.md).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from benchmarks._results import median_seconds, write_results
from hexapod import Hexapod
from hexapod.io import read_recording, read_results, write_recording
from hexapod.io.recording import Recording
from hexapod.pipeline.service import EstimateRequest, Machine, estimate_file
from hexapod.twin.hexapod_twin import simulate_hexapod
from kinematics.forward import ForwardSolver
from tests.daq_files import SUFFIX, write_daq

FORMATS = ("csv", "npz", *SUFFIX)


def looped(rec: Recording, samples: int) -> Recording:
    """``rec`` (which starts and ends at rest at home) repeated to ``samples`` rows."""
    pick = np.arange(samples) % len(rec)
    return Recording(t=rec.t[0] + np.arange(samples) * rec.dt, encoders=rec.encoders[pick],
                     accels=rec.accels[pick], source=f"{rec.source} looped")


def write_as(rec: Recording, folder: Path, fmt: str) -> tuple[Path, dict[str, str]]:
    """``rec`` written in ``fmt`` in ``folder``: the path and the channel map that reads it."""
    if fmt in ("csv", "npz"):
        path = folder / f"rec.{fmt}"
        write_recording(path, rec)
        return path, {}
    path = folder / f"rec{SUFFIX[fmt]}"
    return path, write_daq(path, rec.to_columns(), fmt)


def same_estimates(rec: Recording, folder: Path) -> dict[str, object]:
    """Each format's estimate against the CSV path's: True where every number is equal."""
    hexapod = Hexapod.default()
    solver = ForwardSolver.from_model(hexapod.model, home=hexapod.geometry.home_pose)
    out: dict[str, object] = {}
    results = {}
    for fmt in FORMATS:
        path, channels = write_as(rec, folder, fmt)
        request = EstimateRequest(identify=False, channels=channels)
        machine = Machine.load(None, request, hexapod=hexapod, solver=solver)
        estimate_file(path, folder / f"poses_{fmt}.csv", machine, request)
        results[fmt] = read_results(folder / f"poses_{fmt}.csv")
        base = results["csv"]
        out[f"{fmt}_identical"] = all(
            np.array_equal(getattr(results[fmt], name), getattr(base, name), equal_nan=True)
            for name in ("t", "poses", "stds", "lengths", "flags", "covariances"))
        print(f"{fmt}: identical to the CSV path: {out[f'{fmt}_identical']}", flush=True)
    return out


def read_times(rec: Recording, folder: Path, repeats: int) -> dict[str, float]:
    """Write and read times [s] and file sizes [MB] of ``rec`` in each format."""
    figures: dict[str, float] = {}
    for fmt in FORMATS:
        start = time.perf_counter()
        path, channels = write_as(rec, folder, fmt)
        figures[f"{fmt}_write_s"] = time.perf_counter() - start
        figures[f"{fmt}_mb"] = path.stat().st_size / 1e6
        figures[f"{fmt}_read_s"] = median_seconds(
            lambda path=path, channels=channels: read_recording(path, channels=channels),
            repeats=repeats)
        print(f"{fmt}: write {figures[f'{fmt}_write_s']:.1f} s, {figures[f'{fmt}_mb']:.0f} MB, "
              f"read {figures[f'{fmt}_read_s']:.2f} s", flush=True)
        path.unlink()
    return figures


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--hours", type=float, default=1.0, help="length of the read-time run")
    parser.add_argument("--repeats", type=int, default=3, help="reads per format (median)")
    parser.add_argument("--quick", action="store_true", help="small sizes (a smoke test)")
    args = parser.parse_args(argv)
    hours = 0.01 if args.quick else args.hours
    hexapod = Hexapod.default()
    solver = ForwardSolver.from_model(hexapod.model, home=hexapod.geometry.home_pose)
    rec = simulate_hexapod(hexapod, "circle", seed=0, solver=solver).recording
    figures: dict[str, object] = {"recording_samples": len(rec)}
    with tempfile.TemporaryDirectory() as tmp:
        figures["same"] = same_estimates(rec, Path(tmp))
        n = round(hours * 3.6e6)
        figures["hour_samples"] = n
        figures["read"] = read_times(looped(rec, n), Path(tmp), args.repeats)
    same, read = figures["same"], figures["read"]
    md = [
        "# Recording formats: the same estimate, and read time per format", "",
        f"`python -m benchmarks.bench_formats` on the default machine, one run "
        f"({time.strftime('%Y-%m-%d')}); the machine is shared. The circle recording "
        f"({len(rec)} samples) in each format under a DAQ's channel names and units, estimated "
        f"(no identification) and compared to the CSV path's result; then the circle looped to "
        f"{n / 3.6e6:.2f} h at 1 kHz ({n:,} rows, t + 12 channels, float64) written and read "
        f"(`read_recording`, median of {args.repeats}).", "",
        "| format | estimate identical to CSV's (every number) | write [s] | file [MB] | read [s] |",
        "|---|---|---:|---:|---:|",
        *(f"| {fmt} | {'yes' if same[f'{fmt}_identical'] else '**no**'} | "  # type: ignore[index]
          f"{read[f'{fmt}_write_s']:.2f} | {read[f'{fmt}_mb']:.0f} | "  # type: ignore[index]
          f"{read[f'{fmt}_read_s']:.2f} |" for fmt in FORMATS),  # type: ignore[index]
        "",
        "Parquet's file is small here because the looped recording repeats itself (its dictionary "
        "encoding finds the repeats); a real hour of noisy channels compresses far less. Read "
        "times include the checks of `read_recording` (time base, NaN).",
    ]
    if not args.quick:
        write_results("formats", figures, "\n".join(md))
    print("\n".join(md))
    return 0 if all(same.values()) else 1  # type: ignore[union-attr]


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
