"""Forward kinematics: round trip through IK, warm starts, batch = single, explicit failures."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from estimation._infra import compiled
from estimation.errors import ConfigError
from hexapod.workspace import DEFAULT_WORKSPACE
from kinematics import forward_codegen
from kinematics.differential import dimensionless_jacobian
from kinematics.errors import KinematicsError
from kinematics.forward import FKStatus, ForwardSolver
from kinematics.inverse import ik_jacobian, reachable_mask, strut_lengths
from kinematics.model_anchors import minimal_model, read_model_anchors


@pytest.fixture(scope="module")
def solver(hexapod):
    return ForwardSolver.from_model(hexapod.model, home=hexapod.geometry.home_pose)


def _pose_error(x_ref: np.ndarray, x: np.ndarray) -> tuple[float, float]:
    xi = pin.log6(pin.XYZQUATToSE3(x_ref).inverse() * pin.XYZQUATToSE3(x)).vector
    return float(np.abs(xi[:3]).max()), float(np.abs(xi[3:]).max())


def _reachable_poses(geometry, n, seed):
    poses = DEFAULT_WORKSPACE.sample(geometry, n, np.random.default_rng(seed))
    return poses[reachable_mask(geometry.base_anchors, geometry.platform_anchors, poses,
                                geometry.limits)]


def test_anchors_come_from_the_model(hexapod):
    anchors = read_model_anchors(hexapod.model, [(c.leg_frame, c.platform_frame)
                                                 for c in hexapod.closures])
    g = hexapod.geometry
    assert np.abs(anchors.base_anchors - g.base_anchors).max() < 1e-12
    assert np.abs(anchors.platform_anchors - g.platform_anchors).max() < 1e-12
    assert np.allclose(anchors.length_min, g.length_min) and np.allclose(anchors.length_max,
                                                                         g.length_max)


def test_round_trip_10000_poses_single_and_batch(solver, geometry):
    poses = _reachable_poses(geometry, 10_000, seed=0)
    assert len(poses) == 10_000  # the default workspace is fully reachable
    lengths = strut_lengths(geometry.base_anchors, geometry.platform_anchors, poses)
    single = np.empty_like(poses)
    worst = np.zeros(2)
    for k, (x, L) in enumerate(zip(poses, lengths, strict=True)):
        res = solver.solve(L, guess=geometry.home_pose)
        single[k] = pin.SE3ToXYZQUAT(res.pose)
        worst = np.maximum(worst, _pose_error(x, single[k]))
        assert res.residual <= 1e-12 and res.iterations <= 8
    assert worst[0] < 1e-10 and worst[1] < 1e-10, worst
    batch = solver.solve_batch(lengths, guess=geometry.home_pose)
    assert batch.ok.all() and np.all(batch.poses[:, 6] >= 0)
    assert np.abs(batch.poses[:, :3] - poses[:, :3]).max() < 1e-10
    assert np.abs(batch.poses[:, 3:] - poses[:, 3:]).max() < 1e-10  # both qw >= 0
    # same compiled iteration from the same start: batch and single agree to round-off
    single[:, 3:] *= np.sign(single[:, 6:7])
    assert np.abs(single - batch.poses).max() < 1e-14


def test_warm_start_along_a_trajectory_takes_few_steps(solver, geometry):
    t = np.linspace(0.0, 1.0, 200)
    offsets = np.zeros((t.size, 6))
    offsets[:, 0] = 0.5 * np.sin(2 * np.pi * t)
    offsets[:, 5] = 0.5 * np.cos(2 * np.pi * t)
    poses = DEFAULT_WORKSPACE.poses_from_offsets(geometry, offsets)
    lengths = strut_lengths(geometry.base_anchors, geometry.platform_anchors, poses)
    solver.reset(poses[0])
    iterations = [solver.solve(L).iterations for L in lengths]
    # steps of ~3 mm / 0.3° between samples: quadratic convergence needs <= 3 Newton steps
    assert max(iterations) <= 3
    assert _pose_error(poses[-1], pin.SE3ToXYZQUAT(solver.solve(lengths[-1]).pose))[0] < 1e-12


def test_condition_reported(solver, geometry):
    res = solver.solve(geometry.home_lengths, guess=geometry.home_pose)
    J = ik_jacobian(geometry.base_anchors, geometry.platform_anchors, geometry.home_pose)
    J = dimensionless_jacobian(J, solver.anchors.length_scale)
    kappa_f = np.linalg.norm(J) * np.linalg.norm(np.linalg.inv(J))
    assert res.condition == pytest.approx(kappa_f, rel=1e-9)
    assert res.iterations == 0


def test_interpreted_fallback_matches_compiled(hexapod, geometry):
    compiled = ForwardSolver.from_model(hexapod.model, home=geometry.home_pose)
    interpreted = ForwardSolver.from_model(hexapod.model, home=geometry.home_pose, compile=False)
    assert not interpreted.compiled
    poses = _reachable_poses(geometry, 50, seed=1)
    lengths = strut_lengths(geometry.base_anchors, geometry.platform_anchors, poses)
    a = compiled.solve_batch(lengths)
    b = interpreted.solve_batch(lengths)
    assert np.abs(a.poses - b.poses).max() < 1e-13
    ra, rb = compiled.solve(lengths[0]), interpreted.solve(lengths[0])
    assert np.abs(pin.SE3ToXYZQUAT(ra.pose) - pin.SE3ToXYZQUAT(rb.pose)).max() < 1e-13
    assert ra.iterations == rb.iterations and ra.condition == pytest.approx(rb.condition)


def test_no_compiler_falls_back(monkeypatch, geometry):
    monkeypatch.setattr(compiled.shutil, "which", lambda name: None)
    f = forward_codegen.build_newton_function(
        read_model_anchors(minimal_model(geometry.base_anchors, geometry.platform_anchors))
    )
    assert forward_codegen.compile_function(f) is None


# -- bad input: each case raises (single) or flags (batch), never a silent pose -----------
def test_nan_length(solver, geometry):
    L = geometry.home_lengths.copy()
    L[2] = np.nan
    with pytest.raises(KinematicsError, match=r"lengths\[2\] \(leg 3\): nan"):
        solver.solve(L)
    batch = solver.solve_batch(np.stack([geometry.home_lengths, L]))
    assert list(batch.status) == [FKStatus.OK, FKStatus.NONFINITE_INPUT]
    assert np.isnan(batch.poses[1]).all()


def test_length_outside_stroke(solver, geometry):
    L = geometry.home_lengths.copy()
    L[4] = geometry.length_max + 1e-6
    with pytest.raises(KinematicsError, match=r"lengths\[4\] \(leg 5\) = 1.400001 m outside"):
        solver.solve(L)
    assert solver.solve_batch(L[None]).status[0] == FKStatus.OUT_OF_STROKE


def test_unreachable_lengths(geometry):
    # a long stroke, so that the lengths pass the stroke check but violate the triangle
    # inequality |L1 - L2| <= |a1 - a2| + |b1 - b2| (0.74 m here): no real pose exists
    a, b = geometry.base_anchors, geometry.platform_anchors
    wide = ForwardSolver.from_model(minimal_model(a, b, 0.05, 5.0), home=geometry.home_pose)
    L = np.array([0.1, 3.0, 0.1, 3.0, 0.1, 3.0])
    assert abs(L[0] - L[1]) > np.linalg.norm(a[0] - a[1]) + np.linalg.norm(b[0] - b[1])
    with pytest.raises(KinematicsError, match=r"did not converge in 40 steps \(residual"):
        wide.solve(L)
    assert wide.solve_batch(L[None]).status[0] == FKStatus.NOT_CONVERGED


def test_guess_far_from_any_solution(solver, geometry):
    far = pin.SE3(pin.exp3(np.array([np.pi * 0.9, 0.0, 0.0])), np.array([3.0, -2.0, -4.0]))
    with pytest.raises(KinematicsError, match=r"solution lies .* from the guess; limit 0.475 m / 1 rad"):
        solver.solve(geometry.home_lengths, guess=far)
    assert solver.solve_batch(geometry.home_lengths[None], guess=far).status[0] == FKStatus.JUMP


def test_failure_keeps_the_warm_start(solver, geometry):
    solver.reset()
    L = geometry.home_lengths.copy()
    L[0] = np.nan
    with pytest.raises(KinematicsError):
        solver.solve(L)
    assert np.array_equal(solver.last_pose, solver.home)


def test_max_condition_beyond_the_ridge_cap_is_refused(hexapod):
    with pytest.raises(ConfigError, match=r"max_condition: 1e\+08; expected in \[1, 1e\+07\]"):
        ForwardSolver.from_model(hexapod.model, max_condition=1e8)


def test_bad_shapes(solver):
    with pytest.raises(KinematicsError, match=r"shape \(5,\); expected \(6,\)"):
        solver.solve(np.ones(5))
    with pytest.raises(KinematicsError, match=r"shape \(3, 5\); expected \(N, 6\)"):
        solver.solve_batch(np.ones((3, 5)))
