"""Learning the play without a reference, from the strut-end accelerometer at reversals."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import signal

from estimation.compensation import fit_backlash_from_accelerometer, play_operator
from estimation.errors import DataError
from estimation.sensors.encoder import EncoderSpec, simulate_encoder

LEAD = 5e-3
DT = 1e-3


def _strut(rng: np.random.Generator, width: float, mode_hz: float, noise_m_s2: float):
    """Sinusoidal strut motion, play, a structural mode; encoder and accelerometer at 5 kHz/1 kHz."""
    fine = 5
    t = np.arange(0.0, 10.0, DT / fine)
    motor = 0.01 * np.sin(2 * np.pi * 0.4 * t) + 0.004 * np.sin(2 * np.pi * 1.1 * t)
    nut = play_operator(motor, width, initial_direction=1)
    w, c = 2 * np.pi * mode_hz, 2 * 0.05 * 2 * np.pi * mode_hz
    nut_dot = np.gradient(nut, t)
    # Base-excited mode: the strut end follows the nut through (c s + w²)/(s² + c s + w²).
    system = signal.StateSpace([[0, 1], [-w * w, -c]], [[0, 0], [w * w, c]], np.eye(2),
                               np.zeros((2, 2)))
    _, out, _ = signal.lsim(system, np.column_stack([nut, nut_dot]), t,
                            X0=[nut[0], 0.0])
    end, end_dot = out[:, 0], out[:, 1]
    accel = w * w * (nut - end) + c * (nut_dot - end_dot)
    pick = slice(None, None, fine)
    gravity_and_bias = 9.1 + 0.01
    reading = accel[pick] + gravity_and_bias + noise_m_s2 * rng.standard_normal(t[pick].size)
    encoder = simulate_encoder(EncoderSpec.paper_bed(), motor[pick], rng)
    return t[pick], encoder, reading


@pytest.mark.parametrize("seed", [0, 1])
def test_recovers_the_play_from_the_accelerometer(seed):
    rng = np.random.default_rng(seed)
    width = rng.uniform(6e-6, 20e-6)
    t, encoder, accel = _strut(rng, width, rng.uniform(20.0, 40.0), 2e-3)
    fit = fit_backlash_from_accelerometer(t, encoder, accel, screw_lead_m=LEAD, source="run")
    comp = fit.compensation
    assert comp.method == "accelerometer" and comp.backlash_identified
    assert fit.reversals >= 8
    # Reference-free, the estimate is rougher than with a laser: within 20 %.
    assert comp.backlash_m == pytest.approx(width, rel=0.2)
    assert comp.backlash_std_m < 0.2 * width


def test_without_reversal_nothing_is_identified():
    t = np.arange(0.0, 2.0, DT)
    encoder = np.round(0.02 * t / 0.5e-6) * 0.5e-6
    fit = fit_backlash_from_accelerometer(t, encoder, np.full(t.size, 9.8), screw_lead_m=LEAD)
    assert not fit.compensation.backlash_identified
    assert fit.compensation.backlash_m == 0.0
    assert any("no reversal" in note for note in fit.notes)


def test_mismatched_lengths_are_a_data_error():
    t = np.arange(0.0, 1.0, DT)
    with pytest.raises(DataError, match="accel_m_s2: shape"):
        fit_backlash_from_accelerometer(t, np.zeros(t.size), np.zeros(t.size - 1),
                                        screw_lead_m=LEAD)
