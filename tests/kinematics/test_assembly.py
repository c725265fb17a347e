"""Assembly modes: Dietmaier's 40-real-solution platform, random platforms against a
20 000-start search, mirror images of planar platforms, and a singular Griffis–Duffy platform."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from scipy.stats import qmc

from kinematics.assembly import DEDUPE_TOL, mirror_starts, sobol_starts, solve_all
from kinematics.errors import KinematicsError
from kinematics.forward import ForwardSolver
from kinematics.inverse import ik_jacobian, strut_lengths
from kinematics.model_anchors import minimal_model

# Dietmaier (1998), "The Stewart-Gough platform of general geometry can have 40 real
# postures": base points A_i, platform points B_i, leg lengths; 40 real solutions.
DIETMAIER_BASE = np.array([
    [0.0, 0.0, 0.0],
    [1.107915, 0.0, 0.0],
    [0.549094, 0.756063, 0.0],
    [0.735077, -0.223935, 0.525991],
    [0.514188, -0.526063, -0.368418],
    [0.590473, 0.094733, -0.205018],
])
DIETMAIER_PLATFORM = np.array([
    [0.0, 0.0, 0.0],
    [0.542805, 0.0, 0.0],
    [0.956919, -0.528915, 0.0],
    [0.665885, -0.353482, 1.402538],
    [0.478359, 1.158742, 0.107672],
    [-0.137087, -0.235121, 0.353913],
])
DIETMAIER_LENGTHS = np.array([1.0, 0.645275, 1.086284, 1.503439, 1.281933, 0.771071])


def griffis_duffy() -> tuple[np.ndarray, np.ndarray]:
    """Equilateral base and platform triangles, each vertex joined to an edge midpoint."""
    def tri(r: float, phase: float) -> np.ndarray:
        k = np.arange(3) * 2 * np.pi / 3 + phase
        return np.c_[r * np.cos(k), r * np.sin(k), np.zeros(3)]

    A, a = tri(1.0, 0.0), tri(0.5, 0.3)
    mid = lambda P, i, j: (P[i] + P[j]) / 2  # noqa: E731
    base = np.array([A[0], mid(A, 0, 1), A[1], mid(A, 1, 2), A[2], mid(A, 2, 0)])
    plat = np.array([mid(a, 0, 1), a[1], mid(a, 1, 2), a[2], mid(a, 2, 0), a[0]])
    return base, plat


@pytest.fixture(scope="module")
def dietmaier_solver():
    return ForwardSolver.from_model(minimal_model(DIETMAIER_BASE, DIETMAIER_PLATFORM, 0.0, 10.0))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_dietmaier_has_40_real_modes(dietmaier_solver, seed):
    modes = solve_all(dietmaier_solver, DIETMAIER_LENGTHS, seed=seed)
    assert modes.count == 40
    # the early exit is what makes it fast: far fewer than the 20 000 allowed starts
    assert modes.n_starts < 5000
    got = strut_lengths(DIETMAIER_BASE, DIETMAIER_PLATFORM, modes.poses)
    assert np.abs(got - DIETMAIER_LENGTHS).max() < 1e-12
    # distinct: every pair of modes differs by far more than the dedupe tolerance
    d = np.abs(modes.poses[:, None, :] - modes.poses[None, :, :]).max(axis=2)
    assert np.min(d[~np.eye(40, dtype=bool)]) > 1e-4
    assert modes.n_singular == 0 and modes.hits.sum() <= modes.n_converged


def random_platform(rng: np.random.Generator, planar: bool = False):
    """Random base (2 m box) and platform (1.2 m box), lengths of a random pose above the base."""
    base, plat = rng.uniform(-1.0, 1.0, (6, 3)), rng.uniform(-0.6, 0.6, (6, 3))
    if planar:
        base[:, 2] = plat[:, 2] = 0.0
    x = np.r_[rng.uniform(-0.3, 0.3, 2), rng.uniform(0.8, 1.4),
              Rotation.random(random_state=rng).as_quat()]
    return base, plat, strut_lengths(base, plat, x)


def same_mode(x: np.ndarray, modes: np.ndarray) -> np.ndarray:
    """(k,) distance from pose x (7,) to each mode (k, 7), over quaternion signs."""
    dq = np.minimum(np.abs(modes[:, 3:] - x[3:]).max(axis=1),
                    np.abs(modes[:, 3:] + x[3:]).max(axis=1))
    return np.abs(modes[:, :3] - x[:3]).max(axis=1) + dq


@pytest.fixture(scope="module")
def random_platforms():
    """20 general platforms with the modes of the earlier search (20 000 random starts)."""
    rng = np.random.default_rng(2024)
    cases = []
    for _ in range(20):
        base, plat, L = random_platform(rng)
        solver = ForwardSolver.from_model(minimal_model(base, plat, 0.0, 10.0))
        ref = solve_all(solver, L, n_starts=20_000, early_exit=False, sampler="random")
        cases.append((base, plat, L, solver, ref))
    return cases


@pytest.mark.slow  # ~10 s; ~40 s when the 20 solvers are first compiled
def test_no_mode_lost_on_random_platforms(random_platforms):
    counts = []
    for base, plat, L, solver, ref in random_platforms:
        for seed in (0, 1):
            modes = solve_all(solver, L, seed=seed)
            for x in ref.poses:
                assert same_mode(x, modes.poses).min() < DEDUPE_TOL
            assert np.abs(strut_lengths(base, plat, modes.poses) - L).max() < 1e-12
            assert modes.n_starts < 3000
        counts.append(ref.count)
    assert max(counts) >= 4  # the set is not only the trivial pair of mirror-like modes


def test_mirror_image_of_a_planar_platform_is_a_mode():
    rng = np.random.default_rng(7)
    for _ in range(5):
        base, plat, L = random_platform(rng, planar=True)
        solver = ForwardSolver.from_model(minimal_model(base, plat, 0.0, 10.0))
        modes = solve_all(solver, L)
        mirrored = mirror_starts(solver, modes.poses)
        # exact for planar base and platform: the mirrored pose has the same lengths
        assert np.abs(strut_lengths(base, plat, mirrored) - L).max() < 1e-9
        for x in mirrored:
            assert same_mode(x, modes.poses).min() < 1e-6
        assert modes.count % 2 == 0


def test_sobol_starts_cover_rotations_uniformly(dietmaier_solver):
    L = DIETMAIER_LENGTHS
    starts = sobol_starts(dietmaier_solver, L, qmc.Sobol(5, seed=3), 4096)
    k = int(np.argmin(L))
    got = strut_lengths(DIETMAIER_BASE, DIETMAIER_PLATFORM, starts)[:, k]
    assert np.abs(got - L[k]).max() < 1e-12
    q = starts[:, 3:]
    assert np.abs(np.linalg.norm(q, axis=1) - 1).max() < 1e-12
    # uniform on SO(3): E[q qᵀ] = I/4; a Sobol set of 4096 gets it to well under 1 %
    assert np.abs(q.T @ q / len(q) - np.eye(4) / 4).max() < 5e-3


def test_griffis_duffy_is_reported_singular():
    base, plat = griffis_duffy()
    x = np.r_[0.1, 0.05, 1.0, Rotation.from_rotvec([0.1, 0.2, 0.3]).as_quat()]
    s = np.linalg.svd(ik_jacobian(base, plat, x), compute_uv=False)
    assert s[-1] / s[0] < 1e-12  # architecturally singular: rank-deficient at any pose
    solver = ForwardSolver.from_model(minimal_model(base, plat, 0.0, 10.0))
    L = strut_lengths(base, plat, x)
    with pytest.raises(KinematicsError, match="converged starts end at singular poses"):
        solve_all(solver, L, n_starts=1000)
    # even started at the true pose, the single solver refuses to return it
    with pytest.raises(KinematicsError, match=r"condition number .* > limit 1e\+06"):
        solver.solve(L, guess=x)


def test_no_real_mode(dietmaier_solver):
    L = DIETMAIER_LENGTHS.copy()
    L[1] = 4.0  # |L1 - L2| = 3 m > |A1 - A2| + |B1 - B2| = 1.65 m
    with pytest.raises(KinematicsError, match="no real assembly mode found"):
        solve_all(dietmaier_solver, L, n_starts=500)
