"""The screw's periodic lead error, learnt from the accelerometer on held-out data, or refused."""

from __future__ import annotations

import numpy as np
import pytest

from estimation.compensation.model import periodic_correction
from estimation.identification import fit_lead_error
from estimation.identification.frequency import encoder_acceleration, transmissibility

FS, LEAD = 1000.0, 5e-3
TRUE = (3e-6, 0.0, 0.0, 1e-6)  # sin 1, sin 2, cos 1, cos 2 [m]


def _strut(speed_m_s: float, coefficients: tuple[float, ...], seed: int = 0):
    """Back-and-forth moves at ``speed_m_s`` through a 40 Hz mode; the accelerometer sees the
    nut (motor plus lead error) through the mode, plus 2 mm/s² of noise."""
    t = np.arange(int(8 * FS)) / FS
    # Smooth out-and-back cruises of 80 mm, rests between.
    phase = np.clip((t % 4.0 - 0.5) / 1.5, 0, 1)
    shape = phase**3 * (10 - 15 * phase + 6 * phase**2)
    stroke = 0.75 * speed_m_s * 1.5
    x = 1.0 + np.where((t % 8.0) < 4.0, stroke * shape, stroke * (1 - shape))
    nut = x + periodic_correction(x, LEAD, coefficients)
    n = t.size
    freq = np.fft.rfftfreq(2 * n, 1 / FS)
    end_acc = np.fft.irfft(np.fft.rfft(encoder_acceleration(nut, 1 / FS), 2 * n)
                           * transmissibility(freq, 40.0, 0.03), 2 * n)[:n]
    encoder = np.round(x / 5e-7) * 5e-7
    return encoder, end_acc + 2e-3 * np.random.default_rng(seed).standard_normal(n)


def test_a_fast_struts_lead_error_is_learnt() -> None:
    encoder, accel = _strut(0.1, TRUE)  # 100 mm/s on a 5 mm lead: 20 Hz, in the mode band
    fit = fit_lead_error(encoder, accel, 1 / FS, screw_lead_m=LEAD, mode_range_hz=(10.0, 400.0))
    assert fit.accepted, fit.reason
    true = periodic_correction(encoder, LEAD, TRUE)
    # Within 20 % of the error it corrects (the noise and the moves' ends leave the rest).
    assert np.std(true - fit.correction(encoder)) < 0.2 * np.std(true)
    assert min(fit.held_out_gain) > 0.0


def test_no_lead_error_is_refused_with_the_reason() -> None:
    encoder, accel = _strut(0.2, (0.0, 0.0, 0.0, 0.0))
    fit = fit_lead_error(encoder, accel, 1 / FS, screw_lead_m=LEAD, mode_range_hz=(10.0, 400.0))
    assert not fit.accepted and fit.reason
    np.testing.assert_array_equal(fit.correction(encoder), 0.0)


def test_a_slow_strut_cannot_show_it() -> None:
    encoder, accel = _strut(0.005, TRUE)  # 1 Hz: far below any mode's band
    fit = fit_lead_error(encoder, accel, 1 / FS, screw_lead_m=LEAD, mode_range_hz=(10.0, 400.0))
    assert not fit.accepted
    assert "never moves fast enough" in fit.reason


@pytest.mark.parametrize("speed", [0.2])
def test_the_strut_identification_reports_it(speed: float) -> None:
    from estimation.identification import identify_strut

    encoder, accel = _strut(speed, TRUE)
    t = np.arange(encoder.size) / FS
    ident = identify_strut(t, encoder, accel, screw_lead_m=LEAD, mode_range_hz=(10.0, 400.0))
    assert ident.lead is not None and ident.lead.accepted
    assert "lead error" in ident.message
    assert ident.to_dict(include_frf=False)["lead_error"]["accepted"] is True
