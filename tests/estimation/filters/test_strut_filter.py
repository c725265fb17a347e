"""Step-by-step wrapper and whole-recording fusion, including bad input.

``estimation`` must not import ``hexapod``, so the recordings here come from
a small stand-in of the bed: a minimum-jerk move of the motor side, a mode
between it and the strut end, a quantised encoder and a noisy, biased
accelerometer.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import expm

from estimation.errors import DataError
from estimation.filters import (
    FLAGS,
    StrutFilter,
    StrutModelSpec,
    fuse_strut,
    run_filter,
    strut_model,
)
from estimation.sensors.accelerometer import AccelerometerSpec, acceleration_to_volts

FS = 1000.0


def _bed(seed: int, n: int = 2500) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    t = np.arange(n) / FS
    tau = np.clip((t - 0.8) / 0.8, 0, 1)
    x_m = 0.2 * tau**3 * (10 - 15 * tau + 6 * tau**2)
    a_m = np.gradient(np.gradient(x_m, t), t)
    w, c = 2 * np.pi * 27.0, 2 * 0.05 * 2 * np.pi * 27.0
    A = np.array([[0, 1, 0], [-w * w, -c, -1], [0, 0, 0]])
    Phi = expm(A / FS)
    d = np.zeros((n, 2))
    s = np.zeros(3)
    for k in range(n):
        d[k] = s[:2]
        s = Phi @ np.array([s[0], s[1], a_m[k]])
    end_a = -w * w * d[:, 0] - c * d[:, 1]
    return {"t": t, "truth": x_m + d[:, 0], "truth_v": np.gradient(x_m, t) + d[:, 1],
            "encoder": np.round(x_m / 5e-7) * 5e-7,
            "accel": end_a + 0.02 + 2e-3 * rng.standard_normal(n)}


@pytest.fixture(scope="module")
def bed() -> dict[str, np.ndarray]:
    return _bed(0)


def test_step_api_equals_batch_filter(bed: dict[str, np.ndarray]) -> None:
    model = strut_model(StrutModelSpec(), 1 / FS)
    z = np.stack([bed["encoder"], bed["accel"]], axis=-1)[:200]
    x0 = np.zeros(model.dim_x)
    P0 = np.diag([1e-14, 1e-8, 1e-4, 1e-11, 1e-6, 1e-12, 1e-8, 1e-2])
    f = StrutFilter(model, x0, P0)
    steps = [f.step(zk) for zk in z]
    run = run_filter(model, z, x0, P0)
    np.testing.assert_allclose(np.array([s.x for s in steps]), run.x, rtol=1e-9, atol=1e-18)
    assert f.state.k == 200


def test_fused_beats_encoder_on_the_stand_in(bed: dict[str, np.ndarray]) -> None:
    fused = fuse_strut(bed["t"], bed["encoder"], bed["accel"])
    err_f = np.std(fused.position - bed["truth"])
    err_e = np.std(bed["encoder"] - bed["truth"])
    # The stand-in has only the mode and quantisation, which the model knows.
    assert err_f < 0.3 * err_e
    assert fused.n_gated == 0 and not fused.flags.any()
    assert np.all(fused.position_std > 0)


def test_nan_samples_are_flagged_and_skipped(bed: dict[str, np.ndarray]) -> None:
    enc, acc = bed["encoder"].copy(), bed["accel"].copy()
    enc[1200], acc[1300] = np.nan, np.nan
    fused = fuse_strut(bed["t"], enc, acc)
    assert fused.flags[1200] == FLAGS["encoder_missing"]
    assert fused.flags[1300] == FLAGS["accel_missing"]
    assert np.all(np.isfinite(fused.position))
    assert np.count_nonzero(fused.flags) == 2


def test_encoder_spike_of_1_mm_is_gated(bed: dict[str, np.ndarray]) -> None:
    enc = bed["encoder"].copy()
    enc[1500] += 1e-3
    clean = fuse_strut(bed["t"], bed["encoder"], bed["accel"])
    fused = fuse_strut(bed["t"], enc, bed["accel"])
    assert fused.flags[1500] & FLAGS["encoder_gated"]
    # The rest of the output is intact: within a few µm of the clean run.
    assert np.max(np.abs(fused.position - clean.position)) < 5e-6


def test_saturated_accelerometer_is_flagged(bed: dict[str, np.ndarray]) -> None:
    spec = AccelerometerSpec.kistler_8304b2()
    acc = bed["accel"].copy()
    acc[1000:1010] = spec.range_m_s2
    fused = fuse_strut(bed["t"], bed["encoder"], acc, accelerometer=spec)
    assert np.all(fused.flags[1000:1010] & FLAGS["accel_saturated"])
    assert np.all(np.isfinite(fused.position))


def test_accelerometer_in_volts_read_as_m_s2_raises(bed: dict[str, np.ndarray]) -> None:
    spec = AccelerometerSpec.kistler_8304b2()
    volts = acceleration_to_volts(bed["accel"], spec)
    with pytest.raises(DataError, match="volts read as m/s"):
        fuse_strut(bed["t"], bed["encoder"], volts, accelerometer=spec)


def test_non_increasing_time_raises(bed: dict[str, np.ndarray]) -> None:
    t = bed["t"].copy()
    t[100] = t[99]
    with pytest.raises(DataError, match=r"t\[100\].*strictly increasing"):
        fuse_strut(t, bed["encoder"], bed["accel"])


def test_gap_raises(bed: dict[str, np.ndarray]) -> None:
    keep = np.ones(bed["t"].size, dtype=bool)
    keep[500:520] = False
    with pytest.raises(DataError, match="gap"):
        fuse_strut(bed["t"][keep], bed["encoder"][keep], bed["accel"][keep])


def test_recording_too_short_for_bias_estimation_raises(bed: dict[str, np.ndarray]) -> None:
    with pytest.raises(DataError, match="too short for bias estimation"):
        fuse_strut(bed["t"][:900], bed["encoder"][900:1800], bed["accel"][900:1800])


def test_wrong_length_raises(bed: dict[str, np.ndarray]) -> None:
    with pytest.raises(DataError, match=r"accel: shape \(10,\)"):
        fuse_strut(bed["t"], bed["encoder"], bed["accel"][:10])


def test_smoother_is_no_worse_than_filter(bed: dict[str, np.ndarray]) -> None:
    causal = fuse_strut(bed["t"], bed["encoder"], bed["accel"])
    smooth = fuse_strut(bed["t"], bed["encoder"], bed["accel"], smooth=True)
    assert np.std(smooth.velocity - bed["truth_v"]) <= np.std(causal.velocity - bed["truth_v"])
    assert np.all(smooth.position_std <= causal.position_std * (1 + 1e-9))


def test_a_motor_model_too_smooth_for_the_move_does_not_gate_the_encoder(
        bed: dict[str, np.ndarray]) -> None:
    # A likelihood fit on gentle moves sizes the motor side's jerk small; the start and
    # stop of a move then look implausible to it. A gated encoder leaves the filter
    # coasting on that model, away from the encoder: the fusion gate (the six-strut
    # estimator's) tolerates what a 3-sigma gate rejects.
    spec = StrutModelSpec(q_jerk=0.05)
    three_sigma = fuse_strut(bed["t"], bed["encoder"], bed["accel"], spec=spec,
                             gate_probability=0.9973)
    fused = fuse_strut(bed["t"], bed["encoder"], bed["accel"], spec=spec)
    assert three_sigma.n_gated > 0  # what the fusion gate is there to avoid
    assert fused.n_gated == 0
    assert np.std(fused.position - bed["truth"]) < np.std(bed["encoder"] - bed["truth"])



def test_an_accelerometer_faulty_from_the_start_leaves_the_strut_on_its_encoder(
        bed: dict[str, np.ndarray]) -> None:
    # Stuck over the whole run: it cannot be zeroed in the first rest, so it is left out, and
    # a wrong mode (15 Hz for 27) cannot add a deflection nothing checks.
    stuck = np.full_like(bed["accel"], round(float(bed["accel"][0]), 6))
    fused = fuse_strut(bed["t"], bed["encoder"], stuck, spec=StrutModelSpec(mode_frequency_hz=15.0),
                       accelerometer=AccelerometerSpec.kistler_8304b2())
    assert (fused.flags & FLAGS["accel_stuck"]).all()
    assert np.std(fused.position - bed["truth"]) <= np.std(bed["encoder"] - bed["truth"])
