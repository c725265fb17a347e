"""Measured frequency response and its peak on a known base-excited mode."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import signal

from estimation.identification import measure_frf, mode_guess, transmissibility


def test_transmissibility_is_one_at_dc_and_peaks_at_the_mode() -> None:
    f = np.array([0.0, 40.0, 1e5])
    H = transmissibility(f, 40.0, 0.02)
    assert H[0] == pytest.approx(1.0)
    # |H(ω)| = sqrt(1 + 4ζ²) / (2ζ) at resonance; it falls off as 2ζω/s far above.
    assert abs(H[1]) == pytest.approx(np.sqrt(1 + 4 * 0.02**2) / (2 * 0.02), rel=1e-12)
    assert abs(H[2]) < 0.02


def test_frf_and_peak_of_a_simulated_mode() -> None:
    rng = np.random.default_rng(7)
    dt, f0, zeta = 1e-3, 63.0, 0.03
    x = rng.standard_normal(20_000)
    w = 2 * np.pi * f0
    sys_c = signal.lti([2 * zeta * w, w * w], [1.0, 2 * zeta * w, w * w])
    sys_d = sys_c.to_discrete(dt, method="bilinear")
    y = signal.lfilter(sys_d.num, sys_d.den, x) + 0.01 * rng.standard_normal(x.size)
    freq, H, coh = measure_frf(x, y, dt, segment_s=1.0)
    band = (freq > 5) & (freq < 400)
    # Against the discrete system's own response (the bilinear map bends the
    # continuous one near Nyquist); Welch with 1 s segments leaves a few % of
    # bias in |H|, most of it at the peak.
    _, expected = signal.freqz(sys_d.num, sys_d.den, worN=freq[band], fs=1 / dt)
    assert np.median(np.abs(np.abs(H[band]) / np.abs(expected) - 1)) < 0.05
    # Coherent where the response stands above the 0.01 output noise.
    assert np.min(coh[(freq > 5) & (freq < 150)]) > 0.9
    guess = mode_guess(freq, H, coh, band_hz=(5.0, 400.0))
    assert abs(guess.frequency_hz - f0) <= 1.0          # one 1 Hz bin
    assert guess.damping == pytest.approx(zeta, rel=0.5)  # half-power width on 1 Hz bins
