"""Randomised single-strut twin runs shared by the fault tests."""

from __future__ import annotations

import numpy as np
import pytest

from hexapod.twin.strut_bed import StrutBedRun, StrutBedSpec, simulate_strut_bed


def random_struts(seed: int, n: int) -> list[StrutBedSpec]:
    """``n`` beds with modes 20-150 Hz and damping 0.01-0.08, drawn from ``seed``."""
    rng = np.random.default_rng(seed)
    return [StrutBedSpec(mode_frequency_hz=float(rng.uniform(20.0, 150.0)),
                         mode_damping=float(rng.uniform(0.01, 0.08))) for _ in range(n)]


@pytest.fixture(scope="session")
def clean_runs() -> list[tuple[StrutBedSpec, StrutBedRun]]:
    """Three randomised struts, one clean run each."""
    beds = random_struts(2026, 3)
    return [(bed, simulate_strut_bed(bed, seed)) for seed, bed in enumerate(beds)]
