"""Every fault kind injected into a twin run: causal and smoothed rows are honest or flagged.

The bar (never silently wrong): a row without flags is within 5σ of the truth
on every axis of its stated covariance, in the causal and in the smoothed
output. The faults are those a real recording brings: a strut out of its
stroke, encoder spikes and steps, accelerometers stuck, flipped, mis-scaled,
dropping out, noisy or saturated, and a lost stretch of time.
"""

from __future__ import annotations

import numpy as np
import pytest

from hexapod.io import Recording
from hexapod.model import Hexapod
from hexapod.pipeline import EstimatorSettings, PoseEstimator, pose_errors
from hexapod.twin.hexapod_twin import TwinRun
from kinematics.forward import ForwardSolver

#: Rows after the warm-up where the faults start (the short run is 2.6 s).
START, STOP = 1000, 1100


def _inject(rec: Recording, kind: str, hexapod: Hexapod) -> Recording:
    t, enc, acc = rec.t.copy(), rec.encoders.copy(), rec.accels.copy()
    span = slice(START, STOP)
    rng = np.random.default_rng(8)
    if kind == "out_of_stroke":
        enc[span, 3] = hexapod.geometry.length_max + 0.01
    elif kind == "encoder_spike":
        enc[START, 2] += 1e-3
    elif kind == "encoder_step":
        enc[START:, 2] += 2e-4  # the encoder slips 0.2 mm and stays there
    elif kind == "accel_stuck":
        acc[START:, 1] = acc[START, 1]
    elif kind == "accel_flipped":
        acc[START:, 1] = 2 * np.median(acc[:200, 1]) - acc[START:, 1]
    elif kind == "accel_scale":
        acc[START:, 1] = acc[START:, 1] * 3.0
    elif kind == "accel_dropout":
        acc[span, 4] = 0.0
    elif kind == "accel_noise":
        acc[span, 4] += rng.normal(0.0, 0.5, STOP - START)
    elif kind == "accel_saturated":
        acc[span, 0] = EstimatorSettings().accelerometers[0].range_m_s2
    elif kind == "time_gap":
        t[START:] += 0.05
    return Recording(t=t, encoders=enc, accels=acc, temperatures=rec.temperatures,
                     reference=rec.reference, source=kind)


KINDS = ("out_of_stroke", "encoder_spike", "encoder_step", "accel_stuck", "accel_flipped",
         "accel_scale", "accel_dropout", "accel_noise", "accel_saturated", "time_gap")


@pytest.mark.parametrize("kind", KINDS)
def test_unflagged_rows_are_within_five_sigma(hexapod: Hexapod, solver: ForwardSolver,
                                              short_run: TwinRun, told: EstimatorSettings,
                                              kind: str) -> None:
    rec = _inject(short_run.recording, kind, hexapod)
    est = PoseEstimator(hexapod, told, solver=solver)
    causal = est.run(rec)
    smoothed = est.run(rec, smooth=True)
    for name, out in (("causal", causal), ("smoothed", smoothed)):
        clean = out.flags == 0
        # The rows before the fault (after the warm-up) stay unflagged: flags are not blanket.
        assert clean[200:START - 300].mean() > 0.9, f"{name}: {clean.sum()} unflagged rows"
        e = pose_errors(out.poses[clean], rec.reference[clean])
        sigma = np.sqrt(np.diagonal(out.covariances[clean], axis1=-2, axis2=-1))
        worst = np.abs(e / sigma).max()
        assert worst <= 5.0, f"{name}: unflagged row at {worst:.1f} sigma"
    # The fault itself is flagged on the causal rows it touches (time gap: the restart).
    assert np.any(causal.flags[START:STOP + 300] != 0)
