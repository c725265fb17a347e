"""FK answered for any platform-fixed frame, its covariance, and one pose type convention."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from kinematics import ForwardSolver, check_reachable, ik_jacobian, strut_lengths
from kinematics.errors import GeometryError, KinematicsError
from kinematics.euler import from_euler
from kinematics.frames import compose, frame_covariance, frame_pose, inverse, named_frame, solve_frame
from kinematics.model_anchors import frame_in_platform
from kinematics.se3 import xyzquat_to_se3


@pytest.fixture(scope="module")
def solver(hexapod):
    return ForwardSolver.from_model(hexapod.model, home=hexapod.geometry.home_pose)


def _pose(geometry):
    shift = np.array([0.03, -0.02, 0.04])
    return from_euler("xyz", [2.0, -1.5, 4.0], geometry.home_pose[:3] + shift, degrees=True)


def test_compose_and_inverse_match_pinocchio():
    rng = np.random.default_rng(0)

    def random_se3() -> pin.SE3:
        return pin.SE3(pin.exp3(rng.normal(size=3)), rng.normal(size=3))

    A = [random_se3() for _ in range(5)]
    B = [random_se3() for _ in range(5)]
    got = compose(np.stack([pin.SE3ToXYZQUAT(a) for a in A]), B)
    for g, a, b in zip(got, A, B, strict=True):
        assert np.allclose(xyzquat_to_se3(g).homogeneous, (a * b).homogeneous, atol=1e-14)
    T = random_se3()
    assert np.allclose(xyzquat_to_se3(inverse(T)).homogeneous, T.inverse().homogeneous, atol=1e-14)


def test_frame_pose_keeps_the_input_type(geometry):
    x = _pose(geometry)
    T_pf = pin.SE3(pin.exp3(np.array([0.0, 0.0, 0.3])), np.array([0.1, 0.0, 0.05]))
    se3 = frame_pose(xyzquat_to_se3(x), T_pf, geometry.home_pose)
    arr = frame_pose(x, T_pf, geometry.home_pose)
    batch = frame_pose(np.stack([x, x]), T_pf)
    lst = frame_pose([xyzquat_to_se3(x)] * 3, T_pf)
    assert isinstance(se3, pin.SE3) and arr.shape == (7,) and batch.shape == (2, 7) and len(lst) == 3
    expected = geometry.T_base_home.inverse() * xyzquat_to_se3(x) * T_pf
    assert np.allclose(se3.homogeneous, expected.homogeneous, atol=1e-14)
    assert np.allclose(xyzquat_to_se3(arr).homogeneous, expected.homogeneous, atol=1e-14)


def test_solve_frame_pose_and_covariance_against_finite_differences(solver, geometry):
    x = _pose(geometry)
    L = strut_lengths(geometry.base_anchors, geometry.platform_anchors, x)
    pivot = pin.SE3(pin.exp3(np.array([0.2, -0.1, 0.4])), np.array([0.05, -0.12, 0.3]))
    P_L = np.diag(np.linspace(1.0, 3.0, 6) * 1e-6) ** 2
    ans = solve_frame(solver, L, pivot, P_lengths=P_L, guess=x)
    assert np.allclose(ans.pose.homogeneous, (xyzquat_to_se3(x) * pivot).homogeneous, atol=1e-12)
    # numerical ∂ξ_pivot/∂L by central differences of the solved pivot pose
    h, J = 1e-7, np.zeros((6, 6))
    for i in range(6):
        dL = np.zeros(6)
        dL[i] = h
        plus = solve_frame(solver, L + dL, pivot, guess=x).pose
        minus = solve_frame(solver, L - dL, pivot, guess=x).pose
        J[:, i] = (pin.log6(ans.pose.inverse() * plus).vector
                   - pin.log6(ans.pose.inverse() * minus).vector) / (2 * h)
    expected = J @ P_L @ J.T
    assert np.abs(ans.covariance - expected).max() < 1e-6 * np.abs(expected).max()
    # the same as transporting the platform's covariance by frame_covariance
    platform = solve_frame(solver, L, "platform", P_lengths=P_L, guess=x).covariance
    assert np.allclose(frame_covariance(platform, pivot), ans.covariance, rtol=1e-12, atol=0)
    # and the model's TCP by name
    tcp = solve_frame(solver, L, "tcp", guess=x).pose
    assert np.allclose(tcp.homogeneous, (xyzquat_to_se3(x) * geometry.T_platform_tcp).homogeneous)
    with pytest.raises(KinematicsError, match="frame: 'pivot'; expected 'platform', 'tcp'"):
        named_frame(solver.anchors, "pivot")


def test_any_model_frame_on_the_platform(hexapod, geometry):
    model = hexapod.model.copy()
    T_pf = pin.SE3(pin.exp3(np.array([0.1, 0.2, -0.3])), np.array([0.02, -0.04, 0.15]))
    jp = model.getJointId("platform_joint")
    model.addFrame(pin.Frame("pivot", jp, T_pf, pin.FrameType.OP_FRAME))
    assert np.allclose(xyzquat_to_se3(frame_in_platform(model, "pivot")).homogeneous, T_pf.homogeneous)
    assert np.allclose(frame_in_platform(model, "tcp"), geometry.tcp_offset)
    with pytest.raises(GeometryError, match="frame 'leg1_rod': not attached to 'platform_joint'"):
        frame_in_platform(model, "leg1_rod")


def test_ik_helpers_take_se3_and_batches(geometry):
    a, b = geometry.base_anchors, geometry.platform_anchors
    x = _pose(geometry)
    T = xyzquat_to_se3(x)
    assert np.array_equal(strut_lengths(a, b, T), strut_lengths(a, b, x))
    assert np.array_equal(ik_jacobian(a, b, T), ik_jacobian(a, b, x))
    assert np.array_equal(check_reachable(a, b, T, geometry.limits), strut_lengths(a, b, x))
    assert strut_lengths(a, b, [T, T, T]).shape == (3, 6)
    assert ik_jacobian(a, b, np.stack([x] * 4).reshape(2, 2, 7)).shape == (2, 2, 6, 6)


def test_solver_results_in_both_pose_types(solver, geometry):
    x = _pose(geometry)
    L = strut_lengths(geometry.base_anchors, geometry.platform_anchors, x)
    single = solver.solve(L, guess=xyzquat_to_se3(geometry.home_pose))
    assert isinstance(single.pose, pin.SE3) and np.allclose(single.xyzquat, x, atol=1e-12)
    batch = solver.solve_batch(np.stack([L, L]), guess=[geometry.T_base_home] * 2)
    assert batch.poses.shape == (2, 7) and np.allclose(batch.poses, x, atol=1e-12)
    assert all(isinstance(T, pin.SE3) for T in batch.as_se3())
    with pytest.raises(KinematicsError, match="guess: 3 poses; expected 1 or 2"):
        solver.solve_batch(np.stack([L, L]), guess=[geometry.T_base_home] * 3)
