"""Learning a compensation with a reference: recovery on a synthetic strut, bad inputs."""

from __future__ import annotations

import math

import numpy as np
import pytest

from estimation.compensation import fit_with_reference, play_operator
from estimation.errors import DataError
from estimation.sensors.encoder import EncoderSpec, lead_error, simulate_encoder

LEAD = 5e-3


def _strut(rng: np.random.Generator, *, width: float, spec: EncoderSpec, reversing: bool = True):
    """A back-and-forth over 50 mm at 1 kHz: encoder (counts) and the nut behind the play."""
    t = np.arange(0.0, 8.0, 1e-3)
    if reversing:
        motor = 0.02 * np.sin(2 * np.pi * 0.35 * t) + 0.005 * np.sin(2 * np.pi * 0.9 * t + 1.0)
    else:
        motor = 0.05 * t / t[-1]
    nut = play_operator(motor + lead_error(spec, motor), width, initial_direction=1)
    encoder = simulate_encoder(spec, motor, rng)
    return t, encoder, nut


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_recovers_a_random_backlash_and_lead_table(seed):
    rng = np.random.default_rng(seed)
    width = rng.uniform(2e-6, 20e-6)
    spec = EncoderSpec.paper_bed(lead_error_amplitude_m=rng.uniform(1e-6, 6e-6),
                                 lead_error_phase_rad=rng.uniform(0, 2 * np.pi),
                                 lead_error_slope=rng.uniform(-6e-5, 6e-5))
    _, encoder, nut = _strut(rng, width=width, spec=spec)
    reference = nut + 0.2e-6 * rng.standard_normal(nut.size)    # a laser at 0.2 µm rms
    fit = fit_with_reference(encoder, reference, screw_lead_m=LEAD, source="bed")
    comp = fit.compensation
    assert fit.notes == () and fit.reversals >= 4
    assert comp.backlash_identified and comp.source == "bed" and comp.method == "reference"
    # Tolerances: the quantisation (0.5 µm counts) and laser noise leave a
    # few 0.1 µm; each estimate within 4 of its own stds and 0.2 µm.
    assert abs(comp.backlash_m - width) < max(4 * comp.backlash_std_m, 0.2e-6)
    assert abs(comp.lead_amplitudes_m[0] - spec.lead_error_amplitude_m) < 0.2e-6
    assert comp.lead_amplitudes_m[1] < 0.2e-6
    # The phase is at encoder reading 0; the encoder reads the motor side here.
    dphi = math.remainder(comp.lead_phases_rad[0] - spec.lead_error_phase_rad, 2 * math.pi)
    assert abs(dphi) < 0.1
    # The table's slope is the cumulative lead error.
    slope = np.diff(comp.table_errors_m) / np.diff(comp.table_positions_m)
    np.testing.assert_allclose(slope, spec.lead_error_slope, atol=1e-5)
    raw = np.sqrt(np.mean((nut - encoder) ** 2))
    left = np.sqrt(np.mean((nut - comp.apply(encoder, initial_direction=1)) ** 2))
    assert left < 0.1 * raw and left < 0.4e-6


def test_without_reversal_the_backlash_is_reported_unidentified():
    rng = np.random.default_rng(4)
    spec = EncoderSpec.paper_bed()
    _, encoder, nut = _strut(rng, width=8e-6, spec=spec, reversing=False)
    fit = fit_with_reference(encoder, nut, screw_lead_m=LEAD)
    assert not fit.compensation.backlash_identified
    assert fit.compensation.backlash_m == 0.0
    assert any("no reversal" in note for note in fit.notes)
    # The lead error is still learned from the one-way travel.
    assert abs(fit.compensation.lead_amplitudes_m[0] - 4e-6) < 0.2e-6


def test_short_travel_drops_the_periodic_part_and_says_so():
    rng = np.random.default_rng(5)
    t = np.arange(0.0, 4.0, 1e-3)
    motor = 1e-3 * np.sin(2 * np.pi * 0.5 * t)
    spec = EncoderSpec.paper_bed()
    nut = play_operator(motor + lead_error(spec, motor), 8e-6)
    fit = fit_with_reference(simulate_encoder(spec, motor, rng), nut, screw_lead_m=LEAD)
    assert fit.compensation.harmonics == 0
    assert any("periodic lead error not identified" in note for note in fit.notes)


def test_reference_with_nan_is_a_data_error_naming_it():
    encoder = np.linspace(0.0, 0.01, 100)
    reference = encoder.copy()
    reference[17] = np.nan
    with pytest.raises(DataError, match=r"reference_m\[17\]"):
        fit_with_reference(encoder, reference, screw_lead_m=LEAD)


def test_reference_of_the_wrong_length_is_a_data_error_naming_it():
    encoder = np.linspace(0.0, 0.01, 100)
    with pytest.raises(DataError, match=r"reference_m: shape \(99,\)"):
        fit_with_reference(encoder, encoder[:99], screw_lead_m=LEAD)
