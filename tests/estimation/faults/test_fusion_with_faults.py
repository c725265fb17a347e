"""``fuse_strut`` on a faulty strut: the fault is flagged, the accelerometer left out, and
the result is no worse than the encoder.

The filter is told the strut's mode and, from the encoder data sheet, how far the nut may
sit from the motor side (the screw's lead error over the stroke): what a user's model file
holds. Errors are against the laser, zeroed at the first sample like the bed's.
"""

from __future__ import annotations

import numpy as np
import pytest

from estimation.filters import FLAGS, StrutModelSpec, fuse_strut

KINDS = ["stuck", "sign", "scale_up", "scale_down", "nan", "zeros", "noise", "jump"]


def _spec(bed) -> StrutModelSpec:
    enc = bed.encoder
    nut = float(np.hypot(abs(enc.lead_error_slope) * bed.move.stroke_m, enc.lead_error_amplitude_m))
    return StrutModelSpec(mode_frequency_hz=bed.mode_frequency_hz, mode_damping=bed.mode_damping,
                          nut_std_m=nut)


def _error(position: np.ndarray, laser: np.ndarray) -> np.ndarray:
    return (position - position[0]) - laser


@pytest.mark.parametrize("kind", KINDS)
def test_fault_is_flagged_and_fusion_is_no_worse_than_the_encoder(clean_runs, kit, kind):
    bit, (a, b), _ = kit.CASES[kind]
    t, enc, acc = kit.batch(clean_runs)
    enc, acc = kit.inject(kind, enc, acc, np.random.default_rng(7))
    bed, run = clean_runs[kit.FAULTY]
    fused = fuse_strut(t, enc[kit.FAULTY], acc[kit.FAULTY], spec=_spec(bed), accelerometer=bed.accelerometer,
                       temperature_c=run.temperature, encoder=bed.encoder)
    flag = FLAGS[bit.name.lower()]
    if kind == "jump":
        assert fused.flags[a] & flag and fused.flags[b] & flag
    else:
        # Noise is judged only once the strut is still (see the detector tests): the
        # first ~0.08 s of the injected burst, before the evidence window, is not covered.
        covered = (fused.flags[a:b] & flag) != 0
        assert covered.mean() >= (0.8 if kind == "noise" else 1.0), (kind, covered.mean())
    e = _error(fused.position, run.laser)
    e_enc = _error(enc[kit.FAULTY], run.laser)
    assert np.std(e) <= np.std(e_enc), (kind, np.std(e) / np.std(e_enc))
    # Samples without any flag keep their stated uncertainty (5 sigma: a Gaussian error
    # exceeds it once in 1.7 million samples).
    clean = fused.flags == 0
    assert clean.mean() > 0.2
    assert np.max(np.abs(e[clean]) / fused.position_std[clean]) <= 5.0

def test_clean_runs_of_randomised_struts_raise_no_flag(clean_runs):
    for bed, run in clean_runs:
        fused = fuse_strut(run.t, run.encoder, run.accel, spec=_spec(bed),
                           accelerometer=bed.accelerometer, temperature_c=run.temperature,
                           encoder=bed.encoder)
        assert not fused.flags.any(), np.bitwise_or.reduce(fused.flags)
        e = _error(fused.position, run.laser)
        assert np.std(e) < np.std(_error(run.encoder, run.laser))
        assert np.max(np.abs(e) / fused.position_std) <= 5.0
