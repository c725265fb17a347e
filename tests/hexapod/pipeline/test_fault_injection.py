"""Every fault kind injected into a twin run: causal and smoothed rows are honest or flagged.

The bar (never silently wrong): a row without flags is within 5σ of the truth
on every axis of its stated covariance, in the causal and in the smoothed
output. The faults are those a real recording brings: a strut out of its
stroke, encoder spikes, steps and slips, encoders stuck, lagging or noisy,
accelerometers stuck, flipped, mis-scaled, dropping out, noisy, saturated or
late, and a lost stretch of time. An episode flags its episode and a stated
recovery (:data:`RECOVERY` rows), not the rest of the run.
"""

from __future__ import annotations

import numpy as np
import pytest

from hexapod.io import Recording
from hexapod.model import Hexapod
from hexapod.pipeline import EstimatorSettings, PoseEstimator, pose_errors
from hexapod.twin.hexapod_twin import TwinRun
from kinematics.forward import ForwardSolver

#: Rows after the warm-up where the faults start (the short run is 2.6 s), at the rest
#: between the two moves.
START, STOP = 1000, 1100
#: Rows of the second move (1.65-2.3 s), where faults of a moving strut start.
MOVE = 1750
#: Rows after an episode's end within which its flags end: the fault tests' window
#: (0.25 s) and one decision, the filter's restart on its encoder.
RECOVERY = 300


def _inject(rec: Recording, kind: str, hexapod: Hexapod) -> Recording:
    t, enc, acc = rec.t.copy(), rec.encoders.copy(), rec.accels.copy()
    span = slice(START, STOP)
    rng = np.random.default_rng(8)
    if kind == "out_of_stroke":
        enc[span, 3] = hexapod.geometry.length_max + 0.01
    elif kind == "out_of_stroke_moving":  # 101 rows out of the stroke during a move
        enc[MOVE:MOVE + 101, 3] = hexapod.geometry.length_max + 0.01
    elif kind == "encoder_spike":
        enc[START, 2] += 1e-3
    elif kind == "encoder_spike_moving":  # one row, during a move
        enc[MOVE, 2] += 1e-3
    elif kind == "encoder_step":
        enc[START:, 2] += 2e-4  # the encoder slips 0.2 mm and stays there
    elif kind == "encoder_slip":  # 16 counts lost every 0.1 s from the second move on
        for k in range(MOVE, len(t), 100):
            enc[k:, 2] -= 8e-6
    elif kind == "encoder_stuck":  # frozen at the rest, through the second move to the end
        enc[START:, 2] = enc[START, 2]
    elif kind == "encoder_stuck_moving":  # frozen for 100 rows of a move
        enc[MOVE:MOVE + 100, 2] = enc[MOVE, 2]
    elif kind == "encoder_lag":  # the counter of the fastest strut 20 samples late
        enc[20:, 0] = rec.encoders[:-20, 0]
    elif kind == "encoder_noise":  # 5 um rms for 100 rows
        enc[span, 2] += rng.normal(0.0, 5e-6, STOP - START)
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
    elif kind == "accel_delayed":  # the fastest strut's accelerometer 10 samples late
        acc[10:, 0] = rec.accels[:-10, 0]
    elif kind == "time_gap":
        t[START:] += 0.05
    return Recording(t=t, encoders=enc, accels=acc, temperatures=rec.temperatures,
                     reference=rec.reference, source=kind)


#: kind: (first faulty row, the row after an episode's last or None for a lasting fault).
KINDS = {
    "out_of_stroke": (START, STOP), "out_of_stroke_moving": (MOVE, MOVE + 101),
    "encoder_spike": (START, START + 1), "encoder_spike_moving": (MOVE, MOVE + 1),
    "encoder_step": (START, None), "encoder_slip": (MOVE, None),
    "encoder_stuck": (START, None), "encoder_stuck_moving": (MOVE, MOVE + 100),
    "encoder_lag": (0, None), "encoder_noise": (START, STOP),
    "accel_stuck": (START, None), "accel_flipped": (START, None), "accel_scale": (START, None),
    "accel_dropout": (START, STOP), "accel_noise": (START, STOP),
    "accel_saturated": (START, STOP), "accel_delayed": (0, None), "time_gap": (START, None),
}


@pytest.mark.parametrize("kind", list(KINDS))
def test_unflagged_rows_are_within_five_sigma(hexapod: Hexapod, solver: ForwardSolver,
                                              short_run: TwinRun, told: EstimatorSettings,
                                              kind: str) -> None:
    onset, end = KINDS[kind]
    rec = _inject(short_run.recording, kind, hexapod)
    est = PoseEstimator(hexapod, told, solver=solver)
    causal = est.run(rec)
    smoothed = est.run(rec, smooth=True)
    for name, out in (("causal", causal), ("smoothed", smoothed)):
        clean = out.flags == 0
        if onset > 0:
            # The rows before the fault (after the warm-up) stay unflagged: flags are not blanket.
            assert clean[200:min(onset, START) - 300].mean() > 0.9, \
                f"{name}: {clean.sum()} unflagged rows"
        e = pose_errors(out.poses[clean], rec.reference[clean])
        sigma = np.sqrt(np.diagonal(out.covariances[clean], axis1=-2, axis2=-1))
        beyond = int(np.count_nonzero(np.abs(e / sigma).max(axis=1, initial=0.0) > 5.0))
        assert beyond == 0, f"{name}: {beyond} unflagged rows beyond 5 sigma"
        if end is not None:
            # An episode flags its episode and its recovery, not the rest of the run.
            late = np.flatnonzero(out.flags[end + RECOVERY:])
            assert late.size == 0, f"{name}: {late.size} rows flagged after the recovery"
    # The fault itself is flagged on the causal rows it touches (time gap: the restart; an
    # encoder stuck at a rest: once the strut moves).
    assert np.any(causal.flags[onset:None if end is None else end + RECOVERY] != 0)
