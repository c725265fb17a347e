"""Tests of the strut-end specific force and the estimator's coupling correction."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from hexapod.geometry import HexapodGeometry
from kinematics import rt_to_xyzquat, strut_lengths, strut_vectors
from kinematics.strut_motion import (
    GRAVITY_BASE,
    anchor_motion,
    axial_specific_force,
    coupling_from_lengths,
    strut_rates,
)


def _motion(t: np.ndarray, seed: int) -> tuple[np.ndarray, ...]:
    """A smooth analytic motion: sinusoidal translation, rotation about a fixed body axis."""
    rng = np.random.default_rng(seed)
    amp, w = rng.uniform(0.01, 0.05, 3), 2 * np.pi * rng.uniform(0.5, 2.0)
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    th_amp = np.deg2rad(5.0)
    home = np.array([0.0, 0.0, 1.0])
    p = home + np.outer(np.sin(w * t), amp)
    v = np.outer(w * np.cos(w * t), amp)
    a = np.outer(-w * w * np.sin(w * t), amp)
    theta, theta_d, theta_dd = th_amp * np.sin(w * t), th_amp * w * np.cos(w * t), \
        -th_amp * w * w * np.sin(w * t)
    R = np.array([pin.exp3(axis * th) for th in theta])
    return rt_to_xyzquat(R, p), v, np.outer(theta_d, axis), a, np.outer(theta_dd, axis)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_specific_force_is_length_acceleration_plus_coupling(seed: int) -> None:
    geometry = HexapodGeometry.default()
    a_i, b_i = geometry.base_anchors, geometry.platform_anchors
    h = 1e-4
    t = np.array([0.3 - h, 0.3, 0.3 + h])
    poses, v, w, acc, alpha = _motion(t, seed)
    f, c = axial_specific_force(a_i, b_i, poses[1], v[1], w[1], acc[1], alpha[1])
    L = strut_lengths(a_i, b_i, poses)
    L_ddot = (L[2] - 2 * L[1] + L[0]) / h**2
    # Central second difference: truncation ~h² L''''/12 (< 1e-6 m/s²), round-off
    # ~4 eps L / h² ≈ 1e-7 m/s²: so 1e-5 m/s² is a generous bound.
    np.testing.assert_allclose(f, L_ddot + c, atol=1e-5)
    # At rest the coupling is only gravity along the strut.
    u = strut_vectors(a_i, b_i, poses[1]) / L[1][:, None]
    zero = np.zeros(3)
    f0, c0 = axial_specific_force(a_i, b_i, poses[1], zero, zero, zero, zero)
    np.testing.assert_allclose(c0, -u @ GRAVITY_BASE, rtol=1e-14)
    np.testing.assert_allclose(f0, c0, rtol=1e-14)


def test_anchor_velocity_matches_finite_difference() -> None:
    geometry = HexapodGeometry.default()
    h = 1e-6
    t = np.array([0.2 - h, 0.2, 0.2 + h])
    poses, v, w, acc, alpha = _motion(t, 5)
    P = strut_vectors(geometry.base_anchors, geometry.platform_anchors, poses)
    P_dot, P_ddot = anchor_motion(geometry.platform_anchors, poses[1], v[1], w[1], acc[1], alpha[1])
    np.testing.assert_allclose(P_dot, (P[2] - P[0]) / (2 * h), atol=1e-8)
    assert P_ddot is not None
    np.testing.assert_allclose(P_ddot, (P[2] - 2 * P[1] + P[0]) / h**2, atol=2e-3)


def test_estimator_correction_from_strut_rates_matches_truth() -> None:
    geometry = HexapodGeometry.default()
    a_i, b_i = geometry.base_anchors, geometry.platform_anchors
    poses, v, w, acc, alpha = _motion(np.array([0.4]), 7)
    P_dot, _ = anchor_motion(b_i, poses[0], v[0], w[0])
    _, _, L_dot, _ = strut_rates(a_i, b_i, poses[0], P_dot)
    c_est = coupling_from_lengths(a_i, b_i, poses[0], L_dot)
    _, c_true = axial_specific_force(a_i, b_i, poses[0], v[0], w[0], acc[0], alpha[0])
    np.testing.assert_allclose(c_est, c_true, atol=1e-12)
    assert np.all(np.abs(c_true) > 5.0)  # gravity dominates on struts inclined ~70°
