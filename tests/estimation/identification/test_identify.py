"""identify_strut on the single-strut bed twin: recovery, excitation test, bad inputs, conservative model."""

from __future__ import annotations

from dataclasses import fields

import numpy as np
import pytest

from estimation.errors import DataError
from estimation.filters import StrutModelSpec, fuse_strut
from estimation.identification import FITTED, conservative_spec, identify_strut
from hexapod.twin.strut_bed import StrutBedSpec, simulate_strut_bed

R_ENCODER = (0.5e-6) ** 2 / 12  # the bed encoder's count (0.5 µm), quantisation variance


def _error(position: np.ndarray, laser: np.ndarray) -> float:
    return float(np.std((position - position[0]) - laser))


@pytest.fixture(scope="module")
def strut55():
    """A strut with a 55 Hz mode, far from the 27 Hz default, and its identification."""
    bed = StrutBedSpec(mode_frequency_hz=55.0, mode_damping=0.03)
    run = simulate_strut_bed(bed, 11)
    return bed, run, identify_strut(run.t, run.encoder, run.accel)


@pytest.fixture(scope="module")
def strut55_known(strut55):
    """The same strut identified as `hexapod strut` does: the sensor's data sheet and the
    bed's nut process ([strut_bed]) known, not fitted."""
    bed, run, _ = strut55
    known = StrutModelSpec(nut_std_m=4e-6, nut_frequency_hz=100.0, nut_damping=0.4)
    return bed, run, identify_strut(run.t, run.encoder, run.accel, accel_bandwidth_hz=300.0,
                                    known=known)


def test_recovers_a_known_mode(strut55) -> None:
    _, run, ident = strut55
    p = ident.parameters["mode_frequency_hz"]
    assert ident.excited and p.identified
    # The benchmark (20 seeded struts, 20-150 Hz) sees a median frequency error of
    # about 1 %; 5 % leaves room for this seed without admitting the 27 Hz default.
    assert p.value == pytest.approx(55.0, rel=0.05)
    assert 0 < p.std < 0.05 * p.value
    assert ident.spec.mode_frequency_hz == p.value
    assert ident.nis_after == pytest.approx(1.0, abs=0.8)
    sf = ident.parameters["scale_factor"]
    # The twin's accelerometer reads 0.5 % high (plus temperature drift).
    assert sf.identified and sf.value == pytest.approx(1.005, abs=0.01)
    assert ident.parameters["bias_m_s2"].value == pytest.approx(np.mean(run.accel[:500]), abs=1e-3)


def test_identified_model_beats_the_encoder_and_the_default(strut55_known) -> None:
    bed, run, ident = strut55_known
    enc = _error(run.encoder, run.laser)
    ident_ratio = _error(fuse_strut(run.t, run.encoder, run.accel, spec=ident.spec,
                                    accelerometer=bed.accelerometer).position, run.laser) / enc
    default_ratio = _error(fuse_strut(run.t, run.encoder, run.accel, spec=StrutModelSpec(),
                                      accelerometer=bed.accelerometer).position, run.laser) / enc
    assert ident_ratio < 0.8          # the bench shows 0.6-0.8 for 50-70 Hz modes
    assert ident_ratio < default_ratio


def test_conservative_spec_is_not_worse_than_the_encoder() -> None:
    # A 120 Hz mode, lightly damped: the fixed 27 Hz default is 2x worse than the
    # encoder on such a strut; the conservative model follows the encoder.
    bed = StrutBedSpec(mode_frequency_hz=120.0, mode_damping=0.01)
    spec = conservative_spec(r_encoder=R_ENCODER, r_accel=1e-4)
    for seed in (1,):
        run = simulate_strut_bed(bed, seed)
        enc = _error(run.encoder, run.laser)
        fused = fuse_strut(run.t, run.encoder, run.accel, spec=spec,
                           accelerometer=bed.accelerometer)
        assert _error(fused.position, run.laser) <= enc
        assert fused.n_gated == 0


def test_no_motion_is_not_identified() -> None:
    rng = np.random.default_rng(5)
    t = np.arange(3000) * 1e-3
    encoder = np.full(t.shape, 0.1)
    accel = 0.01 + 0.003 * rng.standard_normal(t.size)
    ident = identify_strut(t, encoder, accel, r_encoder=R_ENCODER)
    assert not ident.excited
    assert "no motion" in ident.message
    assert all(not ident.parameters[k].identified for k in FITTED)
    assert ident.spec == conservative_spec(r_encoder=R_ENCODER, r_accel=0.003**2)


def test_saturated_accelerometer_is_not_identified() -> None:
    bed = StrutBedSpec(mode_frequency_hz=55.0, mode_damping=0.03)
    run = simulate_strut_bed(bed, 11)
    accel = np.clip(run.accel, -2.0, 2.0)          # a sensor held at its rails
    ident = identify_strut(run.t, run.encoder, accel)
    assert not ident.excited
    assert "saturated" in ident.message


def test_bad_recordings_raise_data_error() -> None:
    bed = StrutBedSpec(mode_frequency_hz=55.0, mode_damping=0.03)
    run = simulate_strut_bed(bed, 11)
    t, enc, acc = run.t, run.encoder, run.accel
    with pytest.raises(DataError, match=r"t: recording of 0.5 s; expected >= 1"):
        identify_strut(t[:500], enc[:500], acc[:500])
    nan_acc = acc.copy()
    nan_acc[1200:1210] = np.nan
    with pytest.raises(DataError, match=r"accel_m_s2\[1200\].*10 non-finite"):
        identify_strut(t, enc, nan_acc)
    with pytest.raises(DataError, match="accel_m_s2: constant"):
        identify_strut(t, enc, np.full(t.shape, 19.6))
    with pytest.raises(DataError, match="encoder_m: shape"):
        identify_strut(t, enc[:-1], acc)
    with pytest.raises(DataError, match=r"no rest of at least 0\.2 s at the start"):
        identify_strut(t[1000:], enc[1000:], acc[1000:])


def test_every_spec_field_has_an_estimate(strut55) -> None:
    _, _, ident = strut55
    names = {f.name for f in fields(StrutModelSpec)} | {"bias_m_s2", "scale_factor"}
    assert set(ident.parameters) == names
    for name in ("nut_damping", "q_bias"):
        assert not ident.parameters[name].identified
