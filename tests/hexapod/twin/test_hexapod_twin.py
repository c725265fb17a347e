"""Tests of the six-strut twin: determinism, truth consistency, sensor readings."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pinocchio as pin
import pytest

from hexapod.errors import ConfigError
from hexapod.model import Hexapod
from hexapod.twin.hexapod_twin import HexapodTwinSpec, TwinRun, simulate_hexapod
from hexapod.twin.toolpath import MotionLimits, concatenate, linear_move
from kinematics import rt_to_xyzquat, strut_lengths, strut_vectors, xyzquat_to_rt
from kinematics.forward import ForwardSolver
from kinematics.strut_motion import GRAVITY_BASE


def _toolpath(hexapod: Hexapod):  # type: ignore[no-untyped-def]
    g = hexapod.geometry
    home = g.T_base_home * g.T_platform_tcp
    goal = home * pin.SE3(pin.exp3(np.array([0.01, 0.0, 0.0])), np.array([-0.02, 0.01, 0.01]))
    limits = MotionLimits(feed=0.1, accel=1.5, jerk=30.0)
    return concatenate(linear_move(home, goal, limits, dt=1e-4, dwell=0.2),
                       linear_move(goal, home, limits, dt=1e-4, dwell=0.2))


@pytest.fixture(scope="module")
def solver(hexapod: Hexapod) -> ForwardSolver:
    return ForwardSolver.from_model(hexapod.model, home=hexapod.geometry.home_pose)


@pytest.fixture(scope="module")
def run(hexapod: Hexapod, solver: ForwardSolver) -> TwinRun:
    return simulate_hexapod(hexapod, _toolpath(hexapod), seed=11, solver=solver)


def test_deterministic_for_a_seed(hexapod: Hexapod, solver: ForwardSolver) -> None:
    g = hexapod.geometry
    home = g.T_base_home * g.T_platform_tcp
    path = linear_move(home, home * pin.SE3(np.eye(3), np.array([0.002, 0.0, 0.0])),
                       dt=1e-4, dwell=0.05)
    first, again, other = (simulate_hexapod(hexapod, path, seed=seed, solver=solver)
                           for seed in (11, 11, 12))
    for name in ("encoders", "accels", "temperatures", "reference"):
        np.testing.assert_array_equal(getattr(again.recording, name),
                                      getattr(first.recording, name))
    assert np.abs(other.recording.accels - first.recording.accels).max() > 1e-4


def test_truth_is_consistent(hexapod: Hexapod, run: TwinRun) -> None:
    g = hexapod.geometry
    # The true platform pose reproduces the true strut lengths (FK to 1e-12 m) ...
    np.testing.assert_allclose(strut_lengths(g.base_anchors, g.platform_anchors,
                                             run.platform_poses), run.lengths, atol=1e-11)
    # ... and the reference is that pose carried to the TCP.
    R, p = xyzquat_to_rt(run.platform_poses)
    T = g.T_platform_tcp
    np.testing.assert_allclose(rt_to_xyzquat(R @ T.rotation, p + R @ T.translation),
                               run.recording.reference, atol=1e-12)
    # The platform follows the command to within the servo lag (~1 mm at 0.1 m/s).
    _, p_cmd = xyzquat_to_rt(run.commanded.poses)
    _, p_true = xyzquat_to_rt(run.recording.reference)
    assert np.abs(p_true - p_cmd).max() < 2e-3


def test_encoders_are_homed_and_close(run: TwinRun) -> None:
    rec = run.recording
    np.testing.assert_allclose(rec.encoders[0], run.lengths[0], atol=1e-15)
    error = np.abs(rec.encoders - run.lengths)
    assert error.max() < 60e-6  # lead error + backlash + deflection, tens of µm
    assert error.max() > 2e-6  # ... but not zero: the encoder does not see the strut end


def test_accelerometers_read_gravity_along_the_strut_at_rest(hexapod: Hexapod,
                                                            run: TwinRun) -> None:
    g = hexapod.geometry
    s = strut_vectors(g.base_anchors, g.platform_anchors, run.platform_poses[:150])
    u = s / np.linalg.norm(s, axis=-1, keepdims=True)
    np.testing.assert_allclose(run.specific_force[:150], -u @ GRAVITY_BASE, atol=1e-4)
    # The reading is the sensor model of that force: scale and bias with their
    # temperature drift; what is left is the tilt leak (sin β ≈ 1.3e-3 of a
    # ~3.7 m/s² transverse force) and averaged noise, inside 8e-3 m/s².
    rest = run.recording.accels[:150].mean(axis=0)
    force = run.specific_force[:150].mean(axis=0)
    d_temp = run.recording.temperatures[:150].mean(axis=0) - 22.0
    for i, strut in enumerate(HexapodTwinSpec().struts):
        a = strut.accelerometer
        expected = ((1 + a.scale_factor_error + a.scale_temp_coeff_per_k * d_temp[i]) * force[i]
                    + a.bias_m_s2 + a.bias_temp_coeff_m_s2_per_k * d_temp[i])
        assert abs(rest[i] - expected) < 8e-3


def test_struts_differ_and_spec_is_checked() -> None:
    spec = HexapodTwinSpec()
    assert len({s.accelerometer.bias_m_s2 for s in spec.struts}) == 6
    assert len({s.mode_frequency_hz for s in spec.struts}) == 6
    with pytest.raises(ConfigError, match="5 specs; expected 6"):
        HexapodTwinSpec(struts=spec.struts[:5])
    with pytest.raises(ConfigError, match="sample rates/oversampling"):
        HexapodTwinSpec(struts=(replace(spec.struts[0], oversample=5), *spec.struts[1:]))
    with pytest.raises(ConfigError, match="accel_output: 'mV'"):
        HexapodTwinSpec(accel_output="mV")
