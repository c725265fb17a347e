"""The randomised twins: widened draws inside their bounds, deterministic, defaults as they were."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hexapod.errors import ConfigError
from hexapod.geometry import HexapodGeometry
from hexapod.twin.floor import floor_acceleration, mode_response_to_floor
from hexapod.twin.randomised import StrutRanges, oversample_for, random_strut, random_twin
from hexapod.twin.randomised_motion import MOVE_KINDS, random_move, random_toolpath
from hexapod.twin.strut_bed import MoveSpec, StrutBedSpec, move_command

WIDE = StrutRanges.widened()


def _inside(value: float, bounds: tuple[float, float]) -> bool:
    return bounds[0] * (1 - 1e-12) <= value <= bounds[1] * (1 + 1e-12)


@pytest.mark.parametrize("seed", range(8))
def test_widened_twin_draws_inside_its_bounds(seed: int) -> None:
    spec = random_twin(seed, WIDE)
    fs = spec.sample_rate_hz
    assert _inside(fs, (WIDE.sample_rate_hz[0] - 0.5, WIDE.sample_rate_hz[1] + 0.5))
    assert fs == round(fs) and spec.oversample == oversample_for(fs)
    assert 5_000 <= fs * spec.oversample <= 20_000  # the physics near 10 kHz
    v_floor = spec.floor_vibration_m_s2 / (2 * math.pi * spec.floor_vibration_hz)
    assert _inside(v_floor, WIDE.floor_velocity_m_s)
    assert _inside(spec.floor_vibration_hz, WIDE.floor_vibration_hz)
    orders = {s.accelerometer.bandwidth_order for s in spec.struts}
    assert len(orders) == 1 and orders <= set(WIDE.accel_bandwidth_orders)  # one sensor type
    for s in spec.struts:
        a = s.accelerometer
        assert _inside(s.mode_frequency_hz, WIDE.mode_frequency_hz)
        assert _inside(s.mode_damping, WIDE.mode_damping)
        assert _inside(s.servo_bandwidth_hz, WIDE.servo_bandwidth_hz)
        assert _inside(s.servo_damping, WIDE.servo_damping)
        assert a.bandwidth_hz <= 0.45 * fs * (1 + 1e-12)
        assert a.bandwidth_hz == min(a.bandwidth_hz, WIDE.accel_bandwidth_hz[1])
        assert a.bandwidth_hz >= min(WIDE.accel_bandwidth_hz[0], 0.45 * fs) * (1 - 1e-12)
        assert _inside(a.vibration_noise_g, WIDE.vibration_noise_g)
        assert _inside(a.vibration_corner_hz, WIDE.vibration_corner_hz)
        assert _inside(s.backlash_m, WIDE.backlash_m)
        assert abs(a.bias_m_s2) <= 9.80665 * WIDE.bias_g
        assert s.sample_rate_hz == fs


def test_widened_strut_draws_inside_its_bounds_over_many_seeds() -> None:
    rng = np.random.default_rng(7)
    beds = [random_strut(rng, WIDE) for _ in range(200)]
    modes = np.array([b.mode_frequency_hz for b in beds])
    rates = np.array([b.sample_rate_hz for b in beds])
    assert modes.min() >= 12.0 and modes.max() <= 200.0
    assert rates.min() >= 500.0 and rates.max() <= 5000.0
    # Log-uniform: about as many below the geometric mean as above it.
    assert 0.35 < np.mean(modes < math.sqrt(12.0 * 200.0)) < 0.65
    for b in beds:
        floor_v = b.floor_vibration_m_s2 / (2 * math.pi * b.floor_vibration_hz)
        assert _inside(floor_v, WIDE.floor_velocity_m_s)
        assert b.mode_frequency_hz * 2.5 < b.sample_rate_hz * b.oversample


def test_the_same_seed_draws_the_same_twin_another_seed_another() -> None:
    assert random_twin(3, WIDE) == random_twin(3, WIDE)
    assert random_twin(3, WIDE) != random_twin(4, WIDE)
    a, b = np.random.default_rng(5), np.random.default_rng(5)
    assert random_strut(a, WIDE) == random_strut(b, WIDE)
    assert random_move(a, "reversing") == random_move(b, "reversing")


def test_default_ranges_draw_only_what_they_always_drew() -> None:
    base = StrutBedSpec()
    spec = random_twin(2)
    for s in spec.struts:
        assert (s.sample_rate_hz, s.oversample) == (base.sample_rate_hz, base.oversample)
        assert (s.servo_bandwidth_hz, s.servo_damping) == (base.servo_bandwidth_hz,
                                                           base.servo_damping)
        assert s.accelerometer.bandwidth_hz == base.accelerometer.bandwidth_hz
        assert s.floor_vibration_m_s2 == 0.0
    assert spec.floor_vibration_m_s2 == 0.0
    # The stream after one default strut is where it always was: eight draws.
    a, b = np.random.default_rng(1), np.random.default_rng(1)
    random_strut(a)
    b.random(8)
    assert a.random() == b.random()


@pytest.mark.parametrize("kind", MOVE_KINDS)
def test_moves_of_every_kind(kind: str) -> None:
    move = random_move(np.random.default_rng(0), kind)
    t = np.arange(round(move.total_s * 1000)) / 1000
    x, v, _ = move_command(move, t)
    assert abs(x[-1]) < 1e-12 and abs(v[-1]) < 1e-12  # back home, at rest
    peak = np.abs(v).max()
    assert {"slow": peak < 0.06, "gentle": peak < 0.25, "fast": peak > 0.45,
            "reversing": move.rest_between_s == 0 and move.cycles >= 2}[kind]


def test_a_multi_cycle_move_reverses_without_rest() -> None:
    move = MoveSpec(stroke_m=0.05, move_duration_s=0.5, rest_between_s=0.0, cycles=3)
    t = np.arange(round(move.total_s * 1000)) / 1000
    x, v, _ = move_command(move, t)
    assert move.total_s == pytest.approx(1.0 + 3 * 1.0 + 1.0)
    assert np.sum(np.diff(np.sign(v[np.abs(v) > 1e-6])) != 0) == 5  # out, back: 6 moves
    assert x.max() == pytest.approx(0.05)
    with pytest.raises(ConfigError, match="cycles"):
        MoveSpec(cycles=0)


@pytest.mark.parametrize("kind", MOVE_KINDS)
def test_machine_toolpaths_are_seeded_and_start_and_end_at_home(kind: str) -> None:
    g = HexapodGeometry.default()
    home = g.T_base_home * g.T_platform_tcp
    a = random_toolpath(np.random.default_rng(4), kind, home, 1e-3)
    b = random_toolpath(np.random.default_rng(4), kind, home, 1e-3)
    np.testing.assert_array_equal(a.trajectory.poses, b.trajectory.poses)
    assert np.allclose(a.trajectory.poses[[0, -1], :3], home.translation, atol=1e-9)
    assert np.allclose(np.diff(a.trajectory.t), 1e-3)
    speed = np.linalg.norm(a.trajectory.velocity, axis=1).max()
    assert speed <= a.limits.feed * (1 + 1e-6)


def test_floor_acceleration_has_its_rms_and_shakes_a_mode_as_a_base() -> None:
    dt = 1e-4
    f = floor_acceleration(20_000, dt, 0.05, 20.0, np.random.default_rng(0), axes=3)
    np.testing.assert_allclose(np.sqrt(np.mean(f**2, axis=0)), 0.05)
    # Far below the mode the deflection is quasi-static, y = -a / ω², up to (f/fn)² and the
    # damping's phase lag 2ζ f/fn (a few per cent at 20 Hz against 150 Hz).
    w = 2 * np.pi * 150.0
    y, _ = mode_response_to_floor(f[:, :1], np.array([w]), np.array([2 * 0.05 * w]), dt)
    static = -f[2000:, 0] / w**2
    assert np.sqrt(np.mean((y[2000:, 0] - static) ** 2)) < 0.05 * np.sqrt(np.mean(static**2))
