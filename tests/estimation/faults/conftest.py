"""Randomised single-strut twin runs and the fault injection shared by the fault tests."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from estimation.faults import SensorFault as F
from hexapod.twin.strut_bed import StrutBedRun, StrutBedSpec, simulate_strut_bed

FAULTY = 1                 # the strut of the batch that gets the fault
START, STOP = 1200, 1700   # during the first move (1.0-2.0 s)

# kind: (fault bit, injected samples [start, stop), largest onset delay [samples])
CASES = {
    "stuck": (F.ACCEL_STUCK, (START, STOP), 50),       # one stuck window (0.05 s)
    "sign": (F.ACCEL_SIGN_FLIP, (START, STOP), 250),   # one gain window (0.25 s)
    "scale_up": (F.ACCEL_SCALE, (START, STOP), 250),
    "scale_down": (F.ACCEL_SCALE, (START, STOP), 250),
    "nan": (F.ACCEL_DROPOUT, (1300, 1340), 0),
    "zeros": (F.ACCEL_DROPOUT, (1300, 1340), 5),       # dropout_run_s = 5 samples
    # judged only while still: the 5 Hz low-pass of the encoder must settle first
    "noise": (F.ACCEL_NOISE, (2050, 2450), 400),
    "jump": (F.ENCODER_JUMP, (1500, 1520), 0),
}


def random_struts(seed: int, n: int) -> list[StrutBedSpec]:
    """``n`` beds with modes 20-150 Hz and damping 0.01-0.08, drawn from ``seed``."""
    rng = np.random.default_rng(seed)
    return [StrutBedSpec(mode_frequency_hz=float(rng.uniform(20.0, 150.0)),
                         mode_damping=float(rng.uniform(0.01, 0.08))) for _ in range(n)]


def batch(clean_runs: list[tuple[StrutBedSpec, StrutBedRun]]):
    """Time ``(N,)`` and the struts' encoder, accelerometer stacked ``(S, N)``."""
    t = clean_runs[0][1].t
    return (t, np.stack([run.encoder for _, run in clean_runs]),
            np.stack([run.accel for _, run in clean_runs]))


def inject(kind: str, enc: np.ndarray, acc: np.ndarray, rng: np.random.Generator):
    """Copies of ``enc``, ``acc`` ``(S, N)`` with fault ``kind`` on strut ``FAULTY``."""
    enc, acc = enc.copy(), acc.copy()
    a, sl = acc[FAULTY], slice(START, STOP)
    bias = a[:900].mean()
    if kind == "stuck":
        a[sl] = a[START]
    elif kind == "sign":
        a[sl] = 2 * bias - a[sl]
    elif kind == "scale_up":
        a[sl] = bias + 3.0 * (a[sl] - bias)
    elif kind == "scale_down":
        a[sl] = bias + 0.3 * (a[sl] - bias)
    elif kind == "nan":
        a[1300:1340] = np.nan
    elif kind == "zeros":
        a[1300:1340] = 0.0
    elif kind == "noise":       # 0.3 m/s² rms broadband at the rest between the moves
        a[2050:2450] += 0.3 * rng.standard_normal(400)
    elif kind == "jump":        # a 100 µm count glitch lasting 20 samples
        enc[FAULTY, 1500:1520] += 1e-4
    return enc, acc


@pytest.fixture(scope="session")
def kit() -> SimpleNamespace:
    """The injection helpers above, for the test modules (which cannot import conftest)."""
    return SimpleNamespace(FAULTY=FAULTY, CASES=CASES, batch=batch, inject=inject)


@pytest.fixture(scope="session")
def clean_runs() -> list[tuple[StrutBedSpec, StrutBedRun]]:
    """Three randomised struts, one clean run each."""
    beds = random_struts(2026, 3)
    return [(bed, simulate_strut_bed(bed, seed)) for seed, bed in enumerate(beds)]
