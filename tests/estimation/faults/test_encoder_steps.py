"""The count is in doubt from a jump until it is undone: a glitch closes, a slip stays open."""

from __future__ import annotations

import numpy as np

from estimation.faults import encoder_step_spans


def _ramp(n: int = 400) -> np.ndarray:
    return 1e-4 * np.arange(n) / n  # a slow move: 0.25 um a sample


def _bits(n: int, *rows: int) -> np.ndarray:
    bits = np.zeros(n, dtype=bool)
    for r in rows:
        bits[r:r + 2] = True  # the jump test flags the second differences around a jump
    return bits


def test_a_glitch_is_in_doubt_from_its_jump_to_its_return_only() -> None:
    enc = _ramp()
    enc[100:120] += 1e-4
    spans = encoder_step_spans(enc, _bits(enc.size, 99, 119))
    assert spans[100:120].all()
    assert not spans[:95].any() and not spans[125:].any()


def test_a_slip_of_the_count_is_in_doubt_to_the_end() -> None:
    enc = _ramp()
    enc[200:] += 2e-5
    spans = encoder_step_spans(enc, _bits(enc.size, 199))
    assert spans[200:].all() and not spans[:195].any()


def test_a_spike_that_returns_within_its_jump_opens_no_span() -> None:
    enc = _ramp()
    enc[150] += 1e-3
    spans = encoder_step_spans(enc, _bits(enc.size, 149, 150))
    assert not spans.any()


def test_columns_are_judged_each_on_their_own() -> None:
    enc = np.stack([_ramp(), _ramp()], axis=1)
    enc[200:, 1] += 2e-5
    bits = np.zeros(enc.shape, dtype=bool)
    bits[:, 1] = _bits(enc.shape[0], 199)
    spans = encoder_step_spans(enc, bits)
    assert not spans[:, 0].any() and spans[200:, 1].all()
