"""Where an encoder's count is in doubt: from a jump of its reading until it is undone.

The jump test (:func:`~estimation.faults.detect.detect_faults`, ``ENCODER_JUMP``)
flags the samples around a sudden change of the reading. A spike returns
within its own cluster; a glitch of some samples returns at a later jump; a
slip of the count (lost pulses, a re-homed axis) never returns, and every
later reading carries it. So the reading is in doubt wherever the jumps'
unexplained steps, added up, are not zero: from the jump that opens a step to
the one that closes it, or to the end of the recording.
"""

from __future__ import annotations

import numpy as np

__all__ = ["ENCODER_STEP_THRESHOLD_M", "encoder_step_spans"]

#: A net change of the reading across a jump above this [m] is a step of the count, not a spike.
ENCODER_STEP_THRESHOLD_M = 5e-6

#: Flagged samples closer than this many samples belong to one jump.
CLUSTER_GAP = 3


def encoder_step_spans(encoders: np.ndarray, jump_bits: np.ndarray,
                       threshold_m: float = ENCODER_STEP_THRESHOLD_M) -> np.ndarray:
    """True where the count is in doubt, ``(N,)`` or ``(N, k)`` like ``encoders`` [m].

    ``jump_bits`` (same shape, bool) marks the samples the jump test flagged. A
    cluster's net step is its change of reading less what the velocity before it
    explains; the steps accumulate, and a span is open while their sum exceeds
    ``threshold_m`` [m].
    """
    enc = np.asarray(encoders, dtype=float)
    column = enc.ndim == 1
    enc2 = enc[:, None] if column else enc
    bits = np.asarray(jump_bits, dtype=bool)
    bits2 = bits[:, None] if column else bits
    n = enc2.shape[0]
    out = np.zeros(enc2.shape, dtype=bool)
    for i in range(enc2.shape[1]):
        flagged = np.flatnonzero(bits2[:, i])
        if flagged.size == 0 or n < 3:
            continue
        offset, opened = 0.0, None
        for cluster in np.split(flagged, np.flatnonzero(np.diff(flagged) > CLUSTER_GAP) + 1):
            first, last = max(int(cluster[0]) - 2, 1), min(int(cluster[-1]) + 1, n - 1)
            velocity = enc2[first, i] - enc2[first - 1, i]
            offset += enc2[last, i] - enc2[first, i] - velocity * (last - first)
            if opened is None and abs(offset) > threshold_m:
                opened = first
            elif opened is not None and abs(offset) <= threshold_m:
                out[opened:last, i] = True
                opened = None
        if opened is not None:
            out[opened:, i] = True
    return out[:, 0] if column else out
