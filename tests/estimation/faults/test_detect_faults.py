"""Fault detectors on the single-strut twin: what is found, where, how late, and nothing else.

Faults are injected into one strut of a batch of three randomised struts
(modes 20-150 Hz, damping 0.01-0.08); the detectors must name that strut
only, cover the fault within a window of its onset, and stay silent on the
clean runs.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from estimation.errors import ConfigError, DataError
from estimation.faults import FaultMonitor, FaultSpec, SensorFault, detect_faults
from hexapod.twin.strut_bed import simulate_strut_bed

F = SensorFault

KINDS = ["stuck", "sign", "scale_up", "scale_down", "nan", "zeros", "noise", "jump"]


def test_clean_randomised_struts_raise_no_fault(clean_runs, kit):
    t, enc, acc = kit.batch(clean_runs)
    report = detect_faults(t, enc, acc, accelerometer=clean_runs[0][0].accelerometer,
                           encoder=clean_runs[0][0].encoder)
    assert report.bits.shape == enc.shape
    assert not report.bits.any(), report.summary()
    assert report.summary().count("none") == len(SensorFault)


@pytest.mark.parametrize("kind", KINDS)
def test_injected_fault_is_found_on_its_strut_only(clean_runs, kit, kind):
    bit, (a, b), max_delay = kit.CASES[kind]
    t, enc, acc = kit.batch(clean_runs)
    enc, acc = kit.inject(kind, enc, acc, np.random.default_rng(7))
    bed = clean_runs[0][0]
    report = detect_faults(t, enc, acc, accelerometer=bed.accelerometer, encoder=bed.encoder)
    others = np.delete(report.bits, kit.FAULTY, axis=0)
    assert not others.any(), "a fault on strut 2 was reported on another strut"
    on = (report.bits[kit.FAULTY] & int(bit)) != 0
    onset = int(np.argmax(on[a:])) + a
    assert on[a:].any() and onset - a <= max_delay, (kind, onset - a)
    if bit == F.ENCODER_JUMP:
        # Both edges of the glitch, and nothing between (those counts are consistent).
        assert on[a] and on[b] and not on[a + 3: b].any(), report.intervals(bit, kit.FAULTY)
    else:
        # From its onset the sensor stays flagged (latched tests hold their decision through
        # windows that cannot judge). A gain window straddling the fault's edge mixes good
        # and bad samples: it may call a sign flip a scale fault, or pass for a few samples.
        faulty = report.bits[kit.FAULTY, onset:b] != 0
        assert faulty.mean() >= 0.85, (kind, report.summary())
        if bit in (F.ACCEL_SIGN_FLIP, F.ACCEL_SCALE):
            assert on[a:b].mean() >= 0.5, report.intervals(bit, kit.FAULTY)
        else:
            assert on[onset:b].all(), report.intervals(bit, kit.FAULTY)
        # Offline, each onset moves back over its evidence window: the whole fault is covered.
        assert (report.offline_bits[kit.FAULTY, a:b] != 0).all()
    # Nothing before the fault, and it is cleared by the end of the record.
    assert not (report.bits[kit.FAULTY, : a] != 0).any()
    assert not report.bits[kit.FAULTY, -1]
    assert f"{bit.name}: strut 2:" in report.summary()


def test_streaming_decisions_equal_the_batch_causal_bits(clean_runs, kit):
    # The streaming monitor applies the batch rules to the same trailing windows and
    # filter states, so its bits equal the causal batch bits sample for sample.
    t, enc, acc = kit.batch(clean_runs)
    enc, acc = kit.inject("sign", enc, acc, np.random.default_rng(0))
    enc2, acc2 = kit.inject("nan", enc, acc, np.random.default_rng(0))
    n = 2200
    bed = clean_runs[0][0]
    report = detect_faults(t[:n], enc2[:, :n], acc2[:, :n], accelerometer=bed.accelerometer,
                           encoder=bed.encoder)
    monitor = FaultMonitor(bed.accelerometer, dt=t[1] - t[0], encoder=bed.encoder)
    stream = np.stack([monitor.update(t[k], enc2[:, k], acc2[:, k]) for k in range(n)], axis=-1)
    assert report.bits.any()
    np.testing.assert_array_equal(stream, report.bits)
    assert monitor.state is not None and monitor.state.k == n


def test_streaming_rejects_a_gap(clean_runs):
    bed, run = clean_runs[0]
    monitor = FaultMonitor(bed.accelerometer, dt=1e-3)
    monitor.update(0.0, run.encoder[0], run.accel[0])
    with pytest.raises(DataError, match="one sample period"):
        monitor.update(0.005, run.encoder[1], run.accel[1])


def test_noise_threshold_sits_between_the_data_sheet_and_a_noisy_sensor(clean_runs):
    # The same strut with a sensor 2x and 20x noisier (white and vibration) than its data
    # sheet says; the test flags a density above 5² times the data sheet's.
    bed, _ = clean_runs[0]
    found = []
    for factor in (2.0, 20.0):
        sensor = replace(bed.accelerometer,
                         noise_density_g_per_sqrt_hz=factor * bed.accelerometer.noise_density_g_per_sqrt_hz,
                         vibration_noise_g=factor * bed.accelerometer.vibration_noise_g)
        run = simulate_strut_bed(replace(bed, accelerometer=sensor), 11)
        report = detect_faults(run.t, run.encoder, run.accel, accelerometer=bed.accelerometer)
        found.append(bool(report.intervals(F.ACCEL_NOISE)))
    assert found == [False, True]


def test_bad_spec_and_shapes_raise(clean_runs):
    bed, run = clean_runs[0]
    with pytest.raises(ConfigError, match=r"FaultSpec.window_s: -1"):
        FaultSpec(window_s=-1)
    with pytest.raises(DataError, match="shapes"):
        detect_faults(run.t, run.encoder, run.accel[:-1], accelerometer=bed.accelerometer)
