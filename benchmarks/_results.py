"""Write a benchmark's figures to ``benchmarks/results/<name>.json`` and ``<name>.md``."""

from __future__ import annotations

import json
import platform
import time
from pathlib import Path
from typing import Any

import numpy as np

from hexapod.io import atomic_write

RESULTS = Path(__file__).resolve().parent / "results"


def machine_summary() -> dict[str, Any]:
    """Where and when the figures were measured (no host names)."""
    import os

    return {
        "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "cpu_count": os.cpu_count(),
        "machine": platform.machine(),
    }


def median_seconds(fn, *, repeats: int = 7, number: int = 1) -> float:
    """Median over ``repeats`` of the mean wall time of ``number`` calls of ``fn()`` [s]."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(number):
            fn()
        times.append((time.perf_counter() - start) / number)
    return float(np.median(times))


def write_results(name: str, figures: dict[str, Any], markdown: str) -> Path:
    """Write ``figures`` (+ machine summary) as JSON and ``markdown`` beside it; return the JSON path."""
    RESULTS.mkdir(parents=True, exist_ok=True)
    payload = {"benchmark": name, "machine": machine_summary(), "figures": figures}
    path = RESULTS / f"{name}.json"
    with atomic_write(path) as handle:
        handle.write(json.dumps(payload, indent=2, default=float) + "\n")
    with atomic_write(RESULTS / f"{name}.md") as handle:
        handle.write(markdown.rstrip() + "\n")
    return path
