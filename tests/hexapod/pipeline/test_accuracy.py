"""Tests of the pose errors, NEES and the accuracy table."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from scipy import stats

from hexapod.pipeline.accuracy import accuracy, format_table, nees, nees_interval, pose_errors
from kinematics import se3_to_xyzquat


def _poses_and_errors(n: int, seed: int, scale: float) -> tuple[np.ndarray, ...]:
    rng = np.random.default_rng(seed)
    xi = rng.normal(size=(n, 6)) * scale
    est, ref = np.empty((n, 7)), np.empty((n, 7))
    for k in range(n):
        T = pin.SE3(pin.exp3(rng.normal(size=3)), rng.normal(size=3))
        est[k] = se3_to_xyzquat(T)
        ref[k] = se3_to_xyzquat(T * pin.exp6(pin.Motion(xi[k])))
    return est, ref, xi


def test_pose_errors_recover_the_local_increment() -> None:
    est, ref, xi = _poses_and_errors(50, 0, 1e-3)
    np.testing.assert_allclose(pose_errors(est, ref), xi, atol=1e-12)
    est[3] = np.nan
    assert np.isnan(pose_errors(est, ref)[3]).all()


def test_nees_of_consistent_errors_is_chi2_6() -> None:
    rng = np.random.default_rng(1)
    A = rng.normal(size=(6, 6))
    Sigma = A @ A.T + np.eye(6)
    xi = rng.multivariate_normal(np.zeros(6), Sigma, size=4000)
    values = nees(xi, np.broadcast_to(Sigma, (4000, 6, 6)))
    lo, hi = nees_interval(6, 4000)
    assert lo <= values.mean() <= hi
    # Against the CDF as well: a KS test at 1 % would fail for a wrong dof.
    assert stats.kstest(values, stats.chi2(df=6).cdf).pvalue > 0.01


def test_nees_interval_is_the_chi2_quantile_of_the_sum() -> None:
    lo, hi = nees_interval(6, 20)
    assert lo == stats.chi2.ppf(0.025, 120) / 20 and hi == stats.chi2.ppf(0.975, 120) / 20
    assert lo < 6 < hi


def test_accuracy_and_table() -> None:
    est, ref, xi = _poses_and_errors(200, 2, 1e-5)
    acc = accuracy(est, ref, np.broadcast_to(np.eye(6) * 1e-10, (200, 6, 6)), skip=10)
    assert acc.samples == 190
    R = np.array([pin.exp3(np.zeros(3))])  # noqa: F841 - documents that rotation is local
    angle = np.linalg.norm(xi[10:, 3:], axis=1) * 1e6
    assert acc.orientation_rms_urad == np.sqrt(np.mean(angle**2)).item() or np.isclose(
        acc.orientation_rms_urad, np.sqrt(np.mean(angle**2)), rtol=1e-9)
    assert 5 < acc.nees_mean < 7
    text = format_table({"a row": acc})
    assert "a row" in text and "95 % interval" in text


def test_default_nut_prior_covers_the_twins_screw_offset() -> None:
    # The estimator's nut-offset prior (EstimatorSettings) describes the twin's
    # screw: backlash and lead error of the default strut bed, driven by a
    # strut motion like the default circle's (±10 mm at 0.8 Hz, up to 50 mm/s).
    # A prior smaller than the offset's std would make the TCP covariance
    # optimistic; more than 1.5× it, pessimistic beyond the NEES interval.
    from estimation.sensors.encoder import lead_error
    from hexapod.pipeline import EstimatorSettings
    from hexapod.twin.strut_bed import StrutBedSpec, backlash

    bed = StrutBedSpec()
    t = np.arange(0.0, 5.0, 1e-3)
    motor = 0.01 * np.sin(2 * np.pi * 0.8 * t)
    offset = backlash(motor + lead_error(bed.encoder, motor), bed.backlash_m) - motor
    ratio = [f.nut_std_m / offset.std() for f in EstimatorSettings().filters]
    assert all(1.0 <= r <= 1.5 for r in ratio), ratio


def test_the_table_says_when_a_nees_is_outside_its_interval() -> None:
    from hexapod.pipeline.accuracy import Accuracy

    rows = {"fused, causal": Accuracy(1.0, 2.0, 1.0, 2.0, 5.9, 100),
            "fused, smoothed": Accuracy(1.0, 2.0, 1.0, 2.0, 1.2e8, 100),
            "encoder only (FK)": Accuracy(1.0, 2.0, 1.0, 2.0, float("nan"), 100)}
    last = format_table(rows).splitlines()[-1]
    assert "fused, causal: 5.9 inside it" in last
    assert "fused, smoothed: 1.2e+08 above it: the stated covariance is too small" in last
    assert "encoder only" not in last
