"""Encoder faults judged against the accelerometer: slip, stuck, noise, lag, and a delayed accelerometer.

As the accelerometer's faults (:mod:`test_detect_faults`): injected into one strut of
three randomised struts, found on that strut only, and the streaming monitor's bits
equal the batch's causal bits sample for sample.
"""

from __future__ import annotations

import numpy as np
import pytest

from estimation.errors import ConfigError, DataError
from estimation.faults import FaultMonitor, FaultSpec, SensorFault, detect_faults, encoder_step_spans
from estimation.faults.spec import fault_thresholds

F = SensorFault
SLIPS = (1300, 1400, 1500)


def _inject(kind: str, enc: np.ndarray, acc: np.ndarray, faulty: int):
    enc, acc = enc.copy(), acc.copy()
    e, a = enc[faulty], acc[faulty]
    if kind == "stuck":            # the reading freezes for 0.5 s of the first move
        e[1200:1700] = e[1200]
    elif kind == "slip":           # 16 counts lost three times during the move
        for k in SLIPS:
            e[k:] -= 8e-6
    elif kind == "noise":          # 3 um rms on the reading, at the rest between the moves
        e[2050:2450] += np.random.default_rng(7).normal(0.0, 3e-6, 400)
    elif kind == "lag":            # the counter 20 samples late, all along
        e[20:] = e[:-20].copy()
    elif kind == "delay":          # the accelerometer 20 samples late, all along
        a[20:] = a[:-20].copy()
    return enc, acc


# kind: (the bit, samples flagged offline by some fault, samples where the bit is set causally)
CASES = {
    "stuck": (F.ENCODER_STUCK, (1200, 1700), (1500, 1700)),
    "slip": (F.ENCODER_SLIP, None, None),
    "noise": (F.ENCODER_NOISE, (2050, 2450), (2250, 2450)),
    "lag": (F.ENCODER_LAG, (1100, 4000), (1100, 4000)),
    "delay": (F.ACCEL_DELAY, (1150, 4000), (1150, 4000)),
}


@pytest.fixture(scope="module")
def reports(clean_runs, kit):
    t, enc, acc = kit.batch(clean_runs)
    bed = clean_runs[0][0]
    out = {}
    for kind in CASES:
        e, a = _inject(kind, enc, acc, kit.FAULTY)
        out[kind] = (e, a, detect_faults(t, e, a, accelerometer=bed.accelerometer,
                                          encoder=bed.encoder))
    return out


@pytest.mark.parametrize("kind", list(CASES))
def test_encoder_fault_is_found_on_its_strut_only(reports, kit, kind):
    bit, offline, causal = CASES[kind]
    enc, _, report = reports[kind]
    assert not np.delete(report.bits, kit.FAULTY, axis=0).any(), report.summary()
    on = (report.bits[kit.FAULTY] & int(bit)) != 0
    assert not on[:1000].any(), report.intervals(bit, kit.FAULTY)   # nothing before the fault
    if kind == "slip":
        # Each slip (s, -2s, s in the third difference), and only those samples.
        assert all(on[k:k + 3].any() for k in SLIPS)
        assert on.sum() <= 3 * len(SLIPS), report.intervals(bit, kit.FAULTY)
        # Lost counts never come back: the reading is in doubt from the first slip to the end.
        spans = encoder_step_spans(enc[kit.FAULTY], on, accelerations=reports[kind][1][kit.FAULTY],
                                   dt=report.dt)
        assert spans[SLIPS[0]:].all() and not spans[:SLIPS[0] - 5].any()
        return
    a, b = causal
    assert on[a:b].all(), report.intervals(bit, kit.FAULTY)
    # Offline, the whole fault is covered (a stuck stretch's start by the slip of its stop).
    a, b = offline
    assert (report.offline_bits[kit.FAULTY, a:b] != 0).all()


def test_episodes_end_with_their_fault(reports, kit):
    # A stuck or noisy stretch is released within a window of its end (the encoder moves
    # again; a window of clean counts), not latched to the end of the record.
    for kind in ("stuck", "noise"):
        bit, (_, b), _ = CASES[kind]
        on = (reports[kind][2].bits[kit.FAULTY] & int(bit)) != 0
        assert not on[b + 300:].any(), (kind, reports[kind][2].intervals(bit, kit.FAULTY))


def test_streaming_equals_batch_for_the_encoder_faults(clean_runs, kit):
    # Every new kind at once, each on its own strut: slips and a stuck stretch on strut 2,
    # a lagging encoder on strut 1, a noisy one on strut 3 (and its accelerometer late).
    t, enc, acc = kit.batch(clean_runs)
    enc, acc = _inject("slip", enc, acc, 1)
    enc, acc = _inject("stuck", enc, acc, 1)
    enc, acc = _inject("lag", enc, acc, 0)
    enc, acc = _inject("noise", enc, acc, 2)
    enc, acc = _inject("delay", enc, acc, 2)
    n = 2600
    bed = clean_runs[0][0]
    report = detect_faults(t[:n], enc[:, :n], acc[:, :n], accelerometer=bed.accelerometer,
                           encoder=bed.encoder)
    monitor = FaultMonitor(bed.accelerometer, dt=t[1] - t[0], encoder=bed.encoder)
    stream = np.stack([monitor.update(t[k], enc[:, k], acc[:, k]) for k in range(n)], axis=-1)
    for kind in (F.ENCODER_SLIP, F.ENCODER_STUCK, F.ENCODER_LAG, F.ENCODER_NOISE, F.ACCEL_DELAY):
        assert (report.bits & int(kind)).any(), kind
    np.testing.assert_array_equal(stream, report.bits)


def test_encoder_tests_need_the_encoder_data_sheet(clean_runs, kit):
    # Without the encoder's resolution the count tests do not run (their thresholds are inf).
    bed = clean_runs[0][0]
    thr = fault_thresholds(FaultSpec(), bed.accelerometer, 1e-3)
    assert thr.slip_m == np.inf and thr.encoder_noise_m == np.inf and thr.stuck_m == -np.inf
    t, enc, acc = kit.batch(clean_runs)
    enc, acc = _inject("slip", enc, acc, kit.FAULTY)
    report = detect_faults(t, enc, acc, accelerometer=bed.accelerometer)
    assert not (report.bits & int(F.ENCODER_SLIP | F.ENCODER_NOISE | F.ENCODER_STUCK)).any()


def test_bad_lag_settings_and_accelerations_raise(clean_runs):
    with pytest.raises(ConfigError, match=r"FaultSpec.lag_release_s: 0.02; expected at most"):
        FaultSpec(lag_release_s=0.02)
    with pytest.raises(ConfigError, match=r"FaultSpec.slip_counts: 0"):
        FaultSpec(slip_counts=0)
    enc = np.zeros(100)
    with pytest.raises(DataError, match=r"dt: None"):
        encoder_step_spans(enc, enc > 0, accelerations=enc)
    with pytest.raises(DataError, match=r"accelerations: shape \(99,\)"):
        encoder_step_spans(enc, enc > 0, accelerations=enc[:-1], dt=1e-3)
