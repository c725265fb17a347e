"""EncoderCompensation: the play operator's sign convention and hysteresis, apply, the TOML table."""

from __future__ import annotations

import math

import numpy as np
import pytest

from estimation.compensation import EncoderCompensation, play_operator
from estimation.errors import ConfigError, DataError


def test_play_lags_by_half_the_width_in_the_direction_of_motion():
    x = np.concatenate([np.linspace(0.0, 1e-3, 200), np.linspace(1e-3, 0.0, 200)])
    nut = play_operator(x, 10e-6, initial_direction=1)
    # Outward: nut w/2 behind; inward, once the play is taken up: w/2 ahead.
    assert nut[150] == pytest.approx(x[150] - 5e-6, abs=1e-12)
    assert nut[350] == pytest.approx(x[350] + 5e-6, abs=1e-12)
    # Just after the reversal the nut stands still while the play is taken up.
    assert nut[200] == pytest.approx(nut[199], abs=1e-12)


def test_play_ignores_noise_below_its_width():
    rng = np.random.default_rng(3)
    step = 0.5e-6
    x = np.round((2e-3 + 1.2e-6 * rng.standard_normal(2000)) / step) * step
    nut = play_operator(x, 8e-6, initial_direction=1)
    # A flickering reading well inside the play moves the output at most once
    # to its first engagement (noise peaks), never back and forth.
    assert np.count_nonzero(np.diff(nut) < 0) == 0


def test_apply_is_play_plus_lead_terms():
    comp = EncoderCompensation(
        backlash_m=6e-6, backlash_std_m=1e-7, backlash_identified=True,
        table_positions_m=(0.0, 0.1), table_errors_m=(1e-6, 7e-6), table_stds_m=(1e-7, 1e-7),
        screw_lead_m=5e-3, lead_amplitudes_m=(3e-6,), lead_amplitude_stds_m=(1e-7,),
        lead_phases_rad=(0.4,), lead_phase_stds_rad=(0.01,), method="reference")
    x = np.linspace(0.01, 0.09, 500)
    expected = x - 3e-6 + 1e-6 + 6e-5 * x + 3e-6 * np.sin(2 * np.pi * x / 5e-3 + 0.4)
    np.testing.assert_allclose(comp.apply(x, initial_direction=1), expected, atol=1e-12)
    # Batched over leading axes, time last.
    np.testing.assert_allclose(comp.apply(np.stack([x, x])), np.stack([expected] * 2), atol=1e-12)


def test_apply_rejects_nan():
    with pytest.raises(DataError, match=r"encoder_m\[3\]"):
        EncoderCompensation().apply([0.0, 0.1, 0.2, math.nan])


def _plain(value: object) -> bool:
    if isinstance(value, list):
        return all(isinstance(v, float) for v in value)
    return isinstance(value, (float, int, str, bool))


def test_to_dict_from_dict_round_trip_with_plain_toml_types():
    comp = EncoderCompensation(
        backlash_m=7.9e-6, backlash_std_m=8e-8, backlash_identified=True,
        table_positions_m=(0.55, 0.57, 0.59), table_errors_m=(1e-6, 2e-6, 2.5e-6),
        table_stds_m=(1e-7, 1e-7, 2e-7), screw_lead_m=5e-3,
        lead_amplitudes_m=(4e-6, 2e-7), lead_amplitude_stds_m=(5e-8, 5e-8),
        lead_phases_rad=(1.0, -2.0), lead_phase_stds_rad=(0.01, 0.3), residual_rms_m=6e-7,
        method="reference", source="moves.csv")
    data = comp.to_dict()
    assert all(_plain(v) for v in data.values())
    assert EncoderCompensation.from_dict(data) == comp


@pytest.mark.parametrize(("change", "match"), [
    ({"backlash_m": -1e-6}, r"compensation\.strut2: EncoderCompensation\.backlash_m"),
    ({"table_positions_m": [0.2, 0.1], "table_errors_m": [0.0, 0.0], "table_stds_m": [0.0, 0.0]},
     "table_positions_m"),
    ({"table_errors_m": [0.0, 1.0]}, "table_"),
    ({"lead_amplitudes_m": [1e-6]}, "lead_"),
    ({"backlash_identified": "yes"}, r"strut2\.backlash_identified"),
    ({"pitch": 1.0}, "unknown keys"),
])
def test_from_dict_names_the_bad_field(change, match):
    data = {**EncoderCompensation().to_dict(), **change}
    with pytest.raises(ConfigError, match=match):
        EncoderCompensation.from_dict(data, where="compensation.strut2")
