"""Safe identification: a mode is accepted only where the recording shows it, else the reason."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import signal

from estimation.identification import identify_strut
from estimation.identification.mode_selection import (
    HELD_OUT_MARGIN,
    ResponseHalves,
    mode_rejection,
    select_mode,
)
from hexapod.twin.strut_bed import StrutBedSpec, simulate_strut_bed

DT = 1e-3


def _base_excited(f_hz: float, zeta: float, seed: int, n: int = 8000) -> tuple[np.ndarray, ...]:
    """Broadband motor-side acceleration and the strut end's through a mode (exact bilinear)."""
    rng = np.random.default_rng(seed)
    drive = signal.lfilter(*signal.butter(2, 150.0, fs=1 / DT), rng.normal(size=n))
    w = 2 * np.pi * f_hz
    b, a = signal.bilinear([2 * zeta * w, w * w], [1.0, 2 * zeta * w, w * w], fs=1 / DT)
    end = signal.lfilter(b, a, drive) + 0.02 * rng.normal(size=n)
    return drive, end


def test_the_response_picks_the_mode_not_its_sub_harmonic() -> None:
    drive, end = _base_excited(40.0, 0.03, 1)
    halves = ResponseHalves.measure(drive, end, DT, mode_range_hz=(10.0, 400.0))
    sel = select_mode(halves, candidates_hz=(20.0,))
    assert sel.accepted, sel.reason
    # 1 Hz bins and a Hann window: a few per cent of the frequency at most.
    assert sel.frequency_hz == pytest.approx(40.0, rel=0.03)
    assert 0 < sel.frequency_std < 0.05 * sel.frequency_hz
    assert max(sel.held_out) < HELD_OUT_MARGIN
    # The sub-harmonic explains each half several times worse than the mode does.
    assert min(halves.misfit(20.0, 0.03)) > 3 * max(sel.held_out)


def test_a_mode_outside_the_range_is_refused_with_its_reason() -> None:
    drive, end = _base_excited(40.0, 0.03, 2)
    halves = ResponseHalves.measure(drive, end, DT, mode_range_hz=(60.0, 400.0))
    sel = select_mode(halves)
    assert not sel.accepted
    assert "edge of its range" in sel.reason or "does not explain" in sel.reason


def test_no_mode_in_a_rigid_strut() -> None:
    rng = np.random.default_rng(3)
    drive = rng.normal(size=8000)
    halves = ResponseHalves.measure(drive, drive + 0.05 * rng.normal(size=8000), DT,
                                    mode_range_hz=(10.0, 400.0))
    assert not select_mode(halves).accepted


def test_mode_rejection_is_one_rule() -> None:
    assert mode_rejection(40.0, 0.5, (0.3, 0.4), (10.0, 400.0)) == ""
    assert "does not explain" in mode_rejection(40.0, 0.5, (0.3, 0.9), (10.0, 400.0))
    assert "edge" in mode_rejection(10.1, 0.1, (0.3, 0.4), (10.0, 400.0))
    assert "not constrained" in mode_rejection(40.0, 8.0, (0.3, 0.4), (10.0, 400.0))


@pytest.fixture(scope="module")
def strut30():
    bed = StrutBedSpec(mode_frequency_hz=30.0, mode_damping=0.03)
    return simulate_strut_bed(bed, 5)


def test_identify_strut_refuses_a_mode_outside_its_stated_range(strut30) -> None:
    run = strut30
    inside = identify_strut(run.t, run.encoder, run.accel, accel_bandwidth_hz=300.0)
    assert inside.excited
    assert inside.spec.mode_frequency_hz == pytest.approx(30.0, rel=0.1)
    # Above the bed's lead-error band (0.56 m/s on a 5 mm screw: up to 112 Hz, which the
    # response check does not yet tell from a mode, docs/identification.md).
    outside = identify_strut(run.t, run.encoder, run.accel, accel_bandwidth_hz=300.0,
                             mode_range_hz=(150.0, 450.0))
    assert not outside.excited
    assert "not identified" in outside.message
    assert outside.spec.mode_frequency_hz == 1000.0  # the conservative model


def test_identify_strut_without_motion_says_so(strut30) -> None:
    run = strut30
    still = np.full_like(run.encoder, run.encoder[0])
    ident = identify_strut(run.t, still, run.accel - run.strut_end_acceleration,
                           r_encoder=(0.5e-6) ** 2 / 12)
    assert not ident.excited and "no motion" in ident.message


def test_a_slow_move_that_does_not_excite_the_mode_ends_conservative_with_its_reason() -> None:
    # 5 mm in 3 s on a 120 Hz strut: nothing of the mode shows; a critically damped 13 Hz
    # "mode" fitted the smooth acceleration and was accepted.
    from hexapod.strut_bed_spec import MoveSpec

    bed = StrutBedSpec(mode_frequency_hz=120.0, mode_damping=0.03,
                       move=MoveSpec(stroke_m=0.005, move_duration_s=3.0))
    run = simulate_strut_bed(bed, 5)
    ident = identify_strut(run.t, run.encoder, run.accel, accel_bandwidth_hz=300.0)
    assert not ident.excited
    assert "mode not excited" in ident.message and "critically damped" in ident.message
    assert ident.spec.mode_frequency_hz == 1000.0  # the conservative model
