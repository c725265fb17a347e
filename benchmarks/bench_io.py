"""Start-up and end-to-end wall time of the ``hexapod`` command, and CSV read speed.

Each figure is the median wall time of fresh processes (``python -m hexapod.cli.main ...``), so it
includes the interpreter start and every import a user waits for:

- ``hexapod --help`` and ``hexapod SUB --help`` for every sub-command (goal: <= 0.3 s);
- ``hexapod simulate --out rec.csv`` (the default circle) and ``hexapod estimate rec.csv --out
  poses.csv`` on it;
- ``hexapod.io.read_recording`` of that recording, in process.

Run: ``python -m benchmarks.bench_io`` (writes benchmarks/results/io.json and io.md).
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from benchmarks._results import median_seconds, write_results
from hexapod.cli.main import COMMANDS

ROOT = Path(__file__).resolve().parents[1]


def _wall(argv: list[str], cwd: Path, repeats: int) -> float:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        subprocess.run([sys.executable, "-m", "hexapod.cli.main", *argv], cwd=cwd, env=env,
                       check=True, capture_output=True)
        times.append(time.perf_counter() - start)
    return float(np.median(times))


def main() -> None:
    from hexapod.io import read_recording

    figures: dict[str, float] = {}
    rows = ["| command | median wall time [s] |", "|---|---:|"]
    with tempfile.TemporaryDirectory() as folder:
        cwd = Path(folder)
        subs = [name.rsplit(".", 1)[1].removesuffix("_command") for name in COMMANDS]
        for argv in (["--help"], *[[sub, "--help"] for sub in subs]):
            key = "help" if argv == ["--help"] else f"{argv[0]}_help"
            figures[f"{key}_s"] = _wall(argv, cwd, repeats=7)
            rows.append(f"| `hexapod {' '.join(argv)}` | {figures[f'{key}_s']:.3f} |")
        figures["simulate_s"] = _wall(["simulate", "--out", "rec.csv"], cwd, repeats=3)
        rows.append(f"| `hexapod simulate --out rec.csv` | {figures['simulate_s']:.2f} |")
        figures["estimate_s"] = _wall(["estimate", "rec.csv", "--out", "poses.csv"], cwd, repeats=3)
        rows.append(f"| `hexapod estimate rec.csv --out poses.csv` | {figures['estimate_s']:.2f} |")
        n = len(read_recording(cwd / "rec.csv"))
        figures["read_recording_s"] = median_seconds(lambda: read_recording(cwd / "rec.csv"), repeats=5)
        figures["read_recording_rows"] = n
        rows.append(f"| `read_recording` ({n} rows, in process) | {figures['read_recording_s']:.3f} |")
    md = ("# Command start-up and end-to-end wall time (fresh processes, median)\n\n"
          "Measured on a shared machine: compare ratios, not absolute values.\n\n" + "\n".join(rows))
    write_results("io", figures, md)
    print(md)


if __name__ == "__main__":
    main()
