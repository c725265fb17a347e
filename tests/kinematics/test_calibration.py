"""Geometric calibration maths: Jacobians, recovery of a random machine, identifiability, pose selection."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from estimation.errors import DataError
from hexapod.geometry import HexapodGeometry
from hexapod.workspace import DEFAULT_WORKSPACE
from kinematics.calibration import ReferenceNoise, calibrate, choose_poses, pose_set_identifiability
from kinematics.calibration_identifiability import observability_index
from kinematics.calibration_model import (
    TCP_ROTATION,
    KinematicParameters,
    fk_residual,
    forward_poses,
    gauge_aligned,
    gauge_basis,
    ik_residual,
)

GEOMETRY = HexapodGeometry.default()
NOMINAL = KinematicParameters.nominal(GEOMETRY.base_anchors, GEOMETRY.platform_anchors, GEOMETRY.tcp_offset)
POS_STD, ROT_STD, ENC_STD = 5e-6, 20e-6, 0.5e-6


def _true_machine(rng: np.random.Generator) -> KinematicParameters:
    return NOMINAL.corrected(rng.normal(0.0, 40e-6, 48))


def _measure(true: KinematicParameters, poses: np.ndarray, rng: np.random.Generator,
             positions_only: bool) -> tuple[np.ndarray, np.ndarray]:
    encoders = true.encoder_lengths(poses) + rng.normal(0, ENC_STD, (len(poses), 6))
    tcp = true.tcp_poses(poses)
    ref = tcp[:, :3] + rng.normal(0, POS_STD, (len(poses), 3))
    if positions_only:
        return encoders, ref
    turn = Rotation.from_rotvec(rng.normal(0, ROT_STD, (len(poses), 3)))
    q = (Rotation.from_quat(tcp[:, 3:]) * turn).as_quat()
    return encoders, np.concatenate([ref, q], axis=1)


def _held_out_rms(model: KinematicParameters, true: KinematicParameters, rng: np.random.Generator) -> float:
    poses = DEFAULT_WORKSPACE.sample(GEOMETRY, 60, rng)
    encoders = true.encoder_lengths(poses)
    predicted = model.tcp_poses(forward_poses(model, encoders, poses))
    return float(np.sqrt(np.mean(np.sum((predicted[:, :3] - true.tcp_poses(poses)[:, :3]) ** 2, axis=1))))


def _central_difference(fn, params: KinematicParameters, h: float = 1e-7) -> np.ndarray:
    columns = []
    for k in range(48):
        e = np.zeros(48)
        e[k] = h
        columns.append((fn(params.corrected(e)) - fn(params.corrected(-e))) / (2 * h))
    return np.stack(columns, axis=-1)


def test_residual_jacobians_match_central_differences():
    rng = np.random.default_rng(0)
    params = _true_machine(rng)
    poses = DEFAULT_WORKSPACE.sample(GEOMETRY, 3, rng)
    tcp, encoders = params.tcp_poses(poses), params.encoder_lengths(poses)
    _, J_ik, _ = ik_residual(params, tcp, encoders + 1e-5)
    fd = _central_difference(lambda p: ik_residual(p, tcp, encoders + 1e-5)[0], params)
    np.testing.assert_allclose(J_ik, fd, atol=1e-7)
    _, J_fk, _, _ = fk_residual(params, tcp, encoders, poses)
    fd = _central_difference(lambda p: fk_residual(p, tcp, encoders, poses)[0], params)
    np.testing.assert_allclose(J_fk, fd, atol=1e-6)


@pytest.mark.parametrize("positions_only", [False, True])
def test_recovers_a_random_machine_to_the_instrument_noise(positions_only):
    rng = np.random.default_rng(1)
    true = _true_machine(rng)
    poses = DEFAULT_WORKSPACE.sample(GEOMETRY, 50, rng)
    encoders, ref = _measure(true, poses, rng, positions_only)
    noise = ReferenceNoise(ENC_STD, POS_STD, ROT_STD)
    result = calibrate(NOMINAL, encoders, ref, noise, guess=poses)
    assert result.positions_only == positions_only
    assert result.free[TCP_ROTATION].all() != positions_only
    # a 40 um-per-parameter machine is ~200 um off nominal; after, held-out TCP error within
    # 1.5x the instrument's own radial RMS (sqrt(3) * 5 um)
    assert _held_out_rms(NOMINAL, true, rng) > 50e-6
    assert _held_out_rms(result.parameters, true, rng) < 1.5 * np.sqrt(3) * POS_STD
    # the stated noise is the true noise: reduced chi-square near 1, and the reported stds
    # cover the parameter errors (truth moved into the calibration's gauge)
    assert 0.6 < result.chi2_per_dof < 1.5
    error = (result.correction - gauge_aligned(NOMINAL, NOMINAL.difference(true)))[result.free]
    z = error / result.std[result.free]
    assert np.sqrt(np.mean(z**2)) < 2.0


def test_ik_and_fk_residuals_agree():
    rng = np.random.default_rng(2)
    true = _true_machine(rng)
    poses = DEFAULT_WORKSPACE.sample(GEOMETRY, 40, rng)
    encoders, ref = _measure(true, poses, rng, False)
    noise = ReferenceNoise(ENC_STD, POS_STD, ROT_STD)
    ik = calibrate(NOMINAL, encoders, ref, noise, residual="ik")
    fk = calibrate(NOMINAL, encoders, ref, noise, residual="fk")
    # same data, same noise model, two first-order-equivalent residuals: the estimates differ
    # by far less than their stds
    assert np.max(np.abs(ik.correction - fk.correction)[ik.free] / ik.std[ik.free]) < 0.1


def test_pure_translations_leave_orientation_combinations_unidentified():
    rng = np.random.default_rng(3)
    offsets = np.zeros((40, 6))
    offsets[:, :3] = rng.uniform(-1, 1, (40, 3))
    poses = DEFAULT_WORKSPACE.poses_from_offsets(GEOMETRY, offsets)
    report = pose_set_identifiability(NOMINAL, poses, ReferenceNoise(ENC_STD, POS_STD, ROT_STD),
                                      positions_only=False)
    assert not report.identified
    named = {name for c in report.unidentified for name in c.names}
    assert any(n.startswith("base") for n in named) and any(n.startswith("platform") for n in named)
    encoders, ref = _measure(_true_machine(rng), poses, rng, False)
    with pytest.raises(DataError, match=r"unidentified: .*(base|platform)"):
        calibrate(NOMINAL, encoders, ref, ReferenceNoise(ENC_STD, POS_STD, ROT_STD))


def test_too_few_poses_refused():
    rng = np.random.default_rng(4)
    poses = DEFAULT_WORKSPACE.sample(GEOMETRY, 12, rng)
    encoders, ref = _measure(NOMINAL, poses, rng, True)
    with pytest.raises(DataError, match="12 poses give 36 equations for 39"):
        calibrate(NOMINAL, encoders, ref, ReferenceNoise(ENC_STD, POS_STD))


def test_selected_poses_beat_random_ones():
    rng = np.random.default_rng(5)
    candidates = DEFAULT_WORKSPACE.sample(GEOMETRY, 120, rng)
    noise = ReferenceNoise(ENC_STD, POS_STD)
    selection = choose_poses(NOMINAL, candidates, 20, noise, positions_only=True, exchange_passes=1)
    assert len(set(selection.indices.tolist())) == 20
    random_o1 = [pose_set_identifiability(NOMINAL, candidates[rng.choice(120, 20, replace=False)], noise,
                                          positions_only=True).observability for _ in range(5)]
    assert selection.observability > max(random_o1)


def test_gauge_alignment_meets_the_constraints_and_keeps_the_machine():
    rng = np.random.default_rng(6)
    g = rng.normal(0, 50e-6, 48)
    aligned = gauge_aligned(NOMINAL, g)
    basis = gauge_basis(NOMINAL, np.ones(48, dtype=bool))
    # aligned lies in the span of the gauge basis
    np.testing.assert_allclose(basis @ (basis.T @ aligned), aligned, atol=1e-12)
    # and describes the same machine: same TCP pose from the same lengths (to first order)
    poses = DEFAULT_WORKSPACE.sample(GEOMETRY, 5, rng)
    a, b = NOMINAL.corrected(g), NOMINAL.corrected(aligned)
    lengths = a.encoder_lengths(poses)
    tcp_a = a.tcp_poses(poses)
    tcp_b = b.tcp_poses(forward_poses(b, lengths, poses))
    assert np.max(np.abs(tcp_a[:, :3] - tcp_b[:, :3])) < 1e-8


def test_observability_index_is_zero_when_rank_deficient():
    assert observability_index(np.array([2.0, 1.0, 0.0]), 10) == 0.0
    assert observability_index(np.array([4.0, 1.0]), 4) == pytest.approx(1.0)
