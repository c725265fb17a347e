"""The physics guard on the fused-minus-encoder departure: bound, non-expansive, batch = stream."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from estimation.consistency.guard import GuardSpec, StreamingGuard, guard_departure
from estimation.errors import ConfigError
from estimation.filters import fuse_strut
from estimation.filters.strut_filter import FLAGS, guard_fused
from estimation.identification import identify_strut
from hexapod.twin.strut_bed import StrutBedSpec, simulate_strut_bed

DT = 1e-3


@pytest.mark.parametrize("floor_hz", [10.0, 7.0, 13.3])
def test_batch_and_streaming_decide_the_same(floor_hz: float) -> None:
    rng = np.random.default_rng(0)
    spec = GuardSpec(floor_hz=floor_hz, nut_std_m=1e-6, noise_std_m=1e-7)
    accel, departure = rng.normal(size=700), rng.normal(size=700) * 2e-3
    accel[100] = np.nan
    batch = guard_departure(departure, accel, DT, spec)
    stream = StreamingGuard(spec, DT)
    rows = np.array([stream.step(d, a) for d, a in zip(departure, accel, strict=True)])
    np.testing.assert_array_equal(rows[:, 0], batch.departure)
    np.testing.assert_array_equal(rows[:, 1], batch.bound)
    np.testing.assert_array_equal(rows[:, 2].astype(bool), batch.active)
    assert 0 < batch.active.sum() < 700


def test_a_true_deflection_above_the_floor_is_never_clipped() -> None:
    # A strut whose mode (25 Hz) is above the guard's 10 Hz floor, excited by a
    # chirp: its deflection is -a/ω² - 2ζ/ω · δ', inside the bound.
    t = np.arange(0, 4, DT)
    w, zeta = 2 * np.pi * 25.0, 0.05
    from scipy import signal
    drive = signal.chirp(t, 1.0, 4.0, 60.0) * 2.0
    b, a = signal.bilinear([-1.0], [1.0, 2 * zeta * w, w * w], fs=1 / DT)
    delta = signal.lfilter(b, a, drive)          # deflection under motor acceleration `drive`
    end_accel = drive + np.gradient(np.gradient(delta, DT), DT)
    result = guard_departure(delta, end_accel, DT, GuardSpec(floor_hz=10.0, nut_std_m=0.0))
    assert not result.active.any()


def test_the_clip_never_moves_an_estimate_away_from_a_truth_inside_the_bound() -> None:
    rng = np.random.default_rng(1)
    spec = GuardSpec(floor_hz=10.0, nut_std_m=2e-6)
    accel = rng.normal(size=2000)
    bound = guard_departure(np.zeros(2000), accel, DT, spec).bound
    truth = rng.uniform(-1, 1, 2000) * bound       # where physics allows
    fused = truth + rng.normal(size=2000) * 3 * bound
    clipped = guard_departure(fused, accel, DT, spec).departure
    assert np.all(np.abs(clipped - truth) <= np.abs(fused - truth) + 1e-18)


def test_bad_spec_names_the_field() -> None:
    with pytest.raises(ConfigError, match=r"GuardSpec.floor_hz: 0.0; expected a finite number > 0"):
        GuardSpec(floor_hz=0.0, nut_std_m=1e-6)


@pytest.fixture(scope="module")
def strut22():
    bed = StrutBedSpec(mode_frequency_hz=22.0, mode_damping=0.03)
    run = simulate_strut_bed(bed, 3)
    ident = identify_strut(run.t, run.encoder, run.accel, accel_bandwidth_hz=300.0)
    return bed, run, ident


def _error(position: np.ndarray, laser: np.ndarray) -> float:
    return float(np.std((position - position[0]) - laser))


@pytest.mark.parametrize("factor", [0.3, 3.0])
def test_a_wrong_mode_is_flagged_held_and_let_go(strut22, factor: float) -> None:
    bed, run, ident = strut22
    wrong = replace(ident.spec, mode_frequency_hz=22.0 * factor, mode_damping=0.002,
                    q_mode=0.16, r_accel=ident.spec.r_accel / 20)
    spec = GuardSpec(floor_hz=10.0, nut_std_m=ident.spec.nut_std_m,
                     noise_std_m=float(np.sqrt(ident.spec.r_encoder)))
    raw = fuse_strut(run.t, run.encoder, run.accel, spec=wrong, accelerometer=bed.accelerometer,
                     monitor=None)
    guarded = guard_fused(raw, run.encoder, run.accel, spec)
    on = (guarded.flags & FLAGS["guarded"]) != 0
    enc = _error(run.encoder, run.laser)
    if factor < 1:
        # The soft model runs away from the encoder; the guard holds it to the physics.
        assert _error(raw.position, run.laser) > 3 * enc
        assert on.any() and np.all(guarded.flags[on] & FLAGS["model_mismatch"])
        # A projection onto what the physics allows: never further from the truth.
        assert _error(guarded.position, run.laser) < _error(raw.position, run.laser)
    # Wherever the guard acts it stays within the allowance of the encoder.
    departure = np.abs(guarded.position - run.encoder)
    allowance = guard_departure(raw.position - run.encoder, run.accel - run.accel[:200].mean(),
                                DT, spec).bound
    assert np.all(departure[on] <= allowance[on] * (1 + 1e-9) + 1e-3 * np.abs(run.accel[:200].mean()))


def test_the_guard_lets_go_when_the_departure_is_explained_again() -> None:
    spec = GuardSpec(floor_hz=10.0, nut_std_m=1e-6)
    departure = np.zeros(1000)
    departure[300:400] = 1e-3                      # a 1 mm excursion at rest: unexplained
    result = guard_departure(departure, np.zeros(1000), DT, spec)
    assert result.active[300:400].all() and not result.active[400:].any()
    np.testing.assert_array_equal(result.departure[300:400], result.bound[300:400])
