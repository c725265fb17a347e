"""Where an encoder's count is in doubt: from a jump of its reading until it is undone.

The jump and slip tests (:func:`~estimation.faults.detect.detect_faults`,
``ENCODER_JUMP``, ``ENCODER_SLIP``) flag the samples around a sudden change of
the reading. A spike returns within its own cluster; a glitch of some samples
returns at a later jump; a slip of the count (lost pulses, a re-homed axis)
never returns, and every later reading carries it. So the reading is in doubt
wherever the jumps' unexplained steps, added up, are not zero: from the jump
that opens a step to the one that closes it, or to the end of the recording.

A strut that moves during a glitch (an out-of-stroke episode, a stuck
reading) comes back elsewhere than it left: its steps do not add up to zero,
yet the count is right again. With the strut's accelerations given, a span
also closes at a jump that brings the reading back on the track the motion
allows from farther off it: the track joins the reading where the span opened
with the velocities before it and after the jump (constant acceleration
between), and a motion whose acceleration stays within ``A`` departs from it
by less than ``threshold_m + A·T²/4`` (``T`` the span's duration, ``A`` the
largest acceleration the accelerometer measured over it, about its median: gravity
and the bias do not count). The span closes
when the reading went off the track by more than that within the span and is
back within it just after the jump. Steps smaller than that tolerance (a slip of a few
µm during a move) cannot be told from the motion: their span stays open.
"""

from __future__ import annotations

import numpy as np

from estimation.errors import DataError

__all__ = ["ENCODER_STEP_THRESHOLD_M", "encoder_step_spans"]

#: A net change of the reading across a jump above this [m] is a step of the count, not a spike.
ENCODER_STEP_THRESHOLD_M = 5e-6

#: Flagged samples closer than this many samples belong to one jump.
CLUSTER_GAP = 3

#: Samples the velocities before a span and after a jump are taken over (at most).
VELOCITY_SAMPLES = 10


def _velocity(enc: np.ndarray, stop: int, start: int) -> float:
    """Mean step ``[m/sample]`` of ``enc[start:stop + 1]`` (one sample's if that is all)."""
    start = max(0, min(start, stop - 1))
    return float(enc[stop] - enc[start]) / max(stop - start, 1)


def _column(enc: np.ndarray, flagged: np.ndarray, acc: np.ndarray | None, dt: float,
            threshold_m: float) -> np.ndarray:
    n = enc.size
    out = np.zeros(n, dtype=bool)
    clusters = np.split(flagged, np.flatnonzero(np.diff(flagged) > CLUSTER_GAP) + 1)
    offset, opened, previous_end = 0.0, None, 0
    ref = v_ref = 0.0
    for c, cluster in enumerate(clusters):
        first, last = max(int(cluster[0]) - 2, 1), min(int(cluster[-1]) + 1, n - 1)
        velocity = enc[first] - enc[first - 1]
        offset += enc[last] - enc[first] - velocity * (last - first)
        if opened is None and abs(offset) > threshold_m:
            opened, ref = first, float(enc[first])
            v_ref = _velocity(enc, first, max(first - VELOCITY_SAMPLES, previous_end))
        elif opened is not None and abs(offset) <= threshold_m:
            out[opened:last] = True
            opened = None
        elif opened is not None and acc is not None:
            following = int(clusters[c + 1][0]) - 2 if c + 1 < len(clusters) else n - 1
            after = _velocity(enc, min(last + VELOCITY_SAMPLES, max(following, last + 1), n - 1),
                              last)
            steps = last - opened
            span = acc[opened:last + 1]
            span = span[np.isfinite(span)]
            if span.size:
                a_max = float(np.max(np.abs(span - np.median(span))))
                tolerance = threshold_m + a_max * (steps * dt) ** 2 / 4
                # The track: constant acceleration from the velocity before to the one after.
                s_in = np.arange(steps + 1)
                track = ref + v_ref * s_in + 0.5 * (after - v_ref) * s_in * s_in / steps
                # The reading was off the track by more than the tolerance (a real excursion,
                # not a step the motion could hide) and is back on it after this jump.
                off_track = np.max(np.abs(enc[opened:last + 1] - track)) > tolerance
                if off_track and abs(enc[last] - ref - 0.5 * (v_ref + after) * steps) <= tolerance:
                    out[opened:last] = True
                    opened, offset = None, 0.0
        previous_end = last
    if opened is not None:
        out[opened:] = True
    return out


def encoder_step_spans(encoders: np.ndarray, jump_bits: np.ndarray,
                       threshold_m: float = ENCODER_STEP_THRESHOLD_M, *,
                       accelerations: np.ndarray | None = None, dt: float | None = None
                       ) -> np.ndarray:
    """True where the count is in doubt, ``(N,)`` or ``(N, k)`` like ``encoders`` [m].

    ``jump_bits`` (same shape, bool) marks the samples the jump (and slip) tests
    flagged. A cluster's net step is its change of reading less what the velocity
    before it explains; the steps accumulate, and a span is open while their sum
    exceeds ``threshold_m`` [m]. ``accelerations`` (same shape [m/s²], NaN where
    unusable; gravity and a bias, slow over a span, are harmless) with the sample period
    ``dt`` [s] also close a span where the reading is back on the motion's track
    (see the module's docstring).
    """
    enc = np.asarray(encoders, dtype=float)
    column = enc.ndim == 1
    enc2 = enc[:, None] if column else enc
    bits = np.asarray(jump_bits, dtype=bool)
    bits2 = bits[:, None] if column else bits
    acc2 = None
    if accelerations is not None:
        if dt is None or not (np.isfinite(dt) and dt > 0):
            raise DataError(f"dt: {dt!r}; expected the sample period > 0 s with accelerations")
        acc = np.asarray(accelerations, dtype=float)
        acc2 = acc[:, None] if acc.ndim == 1 else acc
        if acc2.shape != enc2.shape:
            raise DataError(f"accelerations: shape {acc.shape}; expected {enc.shape} like "
                             "encoders")
    n = enc2.shape[0]
    out = np.zeros(enc2.shape, dtype=bool)
    for i in range(enc2.shape[1]):
        flagged = np.flatnonzero(bits2[:, i])
        if flagged.size == 0 or n < 3:
            continue
        out[:, i] = _column(enc2[:, i], flagged, None if acc2 is None else acc2[:, i],
                            float(dt or 0.0), threshold_m)
    return out[:, 0] if column else out
