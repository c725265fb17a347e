"""The forward solver is unit-free: a machine in mm solves exactly as the same machine in m."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from kinematics.errors import KinematicsError
from kinematics.forward import FKStatus, ForwardSolver
from kinematics.inverse import strut_lengths
from kinematics.model_anchors import minimal_model


def _random_machine(rng):
    """A symmetric-like 6-6 machine with randomised radii, pair angles and anchor jitter [m],
    and 200 poses about its home (0, 0, 0.9 m)."""
    k = np.repeat(np.arange(3) * 2 * np.pi / 3, 2)
    side = np.tile([-1.0, 1.0], 3)
    tb = k + side * np.radians(rng.uniform(10, 40)) / 2 + rng.normal(scale=0.02, size=6)
    tp = k + side * (np.pi / 3 - np.radians(rng.uniform(10, 40)) / 2) + rng.normal(scale=0.02, size=6)
    rb, rp = rng.uniform(0.5, 0.8), rng.uniform(0.25, 0.45)
    base = np.c_[rb * np.cos(tb), rb * np.sin(tb), rng.normal(scale=0.01, size=6)]
    platform = np.c_[rp * np.cos(tp), rp * np.sin(tp), rng.normal(scale=0.01, size=6)]
    n = 200
    rot = Rotation.from_rotvec(rng.normal(scale=0.05, size=(n, 3))).as_quat()
    p = np.c_[rng.normal(scale=0.04, size=(n, 2)), 0.9 + rng.normal(scale=0.04, size=n)]
    return base, platform, np.c_[p, rot]


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_mm_and_m_give_the_same_pose_and_iterations(seed):
    rng = np.random.default_rng(seed)
    base, platform, poses = _random_machine(rng)
    home = np.array([0, 0, 0.9, 0, 0, 0, 1.0])
    results = {}
    for k in (1.0, 1000.0):
        solver = ForwardSolver.from_model(minimal_model(k * base, k * platform),
                                          home=np.r_[k * home[:3], home[3:]])
        scaled = np.c_[k * poses[:, :3], poses[:, 3:]]
        L = strut_lengths(k * base, k * platform, scaled)
        single = [solver.solve(L[i], guess=solver.home) for i in range(len(L))]
        batch = solver.solve_batch(L)
        assert batch.ok.all()
        results[k] = (np.array([r.xyzquat for r in single]), [r.iterations for r in single],
                      batch.poses, batch.iterations)
    (x_m, it_m, xb_m, itb_m), (x_mm, it_mm, xb_mm, itb_mm) = results[1.0], results[1000.0]
    assert it_m == it_mm
    assert np.array_equal(itb_m, itb_mm)
    for a, b in ((x_m, x_mm), (xb_m, xb_mm)):
        # relative to the machine's size (translations) and in rad (quaternions)
        assert np.abs(b[:, :3] / 1000.0 - a[:, :3]).max() < 1e-12 * 1.0
        assert np.abs(b[:, 3:] - a[:, 3:]).max() < 1e-12


def test_tolerances_scale_with_the_machine():
    rng = np.random.default_rng(3)
    base, platform, poses = _random_machine(rng)
    m = ForwardSolver.from_model(minimal_model(base, platform))
    mm = ForwardSolver.from_model(minimal_model(1000 * base, 1000 * platform))
    assert mm.residual_tol == pytest.approx(1000 * m.residual_tol, rel=1e-12)
    assert mm.max_jump[0] == pytest.approx(1000 * m.max_jump[0], rel=1e-12)
    assert mm.max_jump[1] == m.max_jump[1]
    # a 1 mm guess error is a small one in either unit
    L = strut_lengths(1000 * base, 1000 * platform, np.c_[1000 * poses[:1, :3], poses[:1, 3:]])[0]
    guess = np.r_[1000 * poses[0, :3] + 1.0, poses[0, 3:]]
    res = mm.solve(L, guess=guess)
    assert np.abs(np.asarray(res.pose.translation) - 1000 * poses[0, :3]).max() < 1e-9
    # and a guess 2 machine sizes away is still refused as a possible other mode, in mm too
    far = np.r_[1000 * poses[0, :3] + [0, 0, 2 * mm.anchors.length_scale], poses[0, 3:]]
    with pytest.raises(KinematicsError, match="from the guess"):
        mm.solve(L, guess=far)
    assert mm.solve_batch(L[None], guess=far).status[0] == FKStatus.JUMP
