"""All real assembly modes of a hexapod for one set of strut lengths, by multi-start Newton.

A general 6-6 platform has 40 complex forward-kinematics solutions, of which up to
40 can be real (Dietmaier 1998). ``solve_all`` runs the batched Newton solver of
:mod:`kinematics.forward` from many starts and keeps the distinct converged poses.
Starts are drawn so that one strut already has its length: a rotation ``R`` and
``p = a_k - R b_k + L_k u`` with ``u`` on the unit sphere, ``k`` the shortest strut.
This covers the whole configuration space reachable by that strut, not only the
neighbourhood of home. By default ``(R, u)`` come from a scrambled Sobol sequence
mapped uniformly onto SO(3) × S² (:func:`sobol_starts`), which spreads a few
thousand starts more evenly than independent draws (:func:`random_starts`).

Early exit. Starts are run in rounds of ``round_starts`` sampled starts. Every mode a
round finds seeds starts for the next round:

- its mirror image: the platform reflected through the least-squares plane of the base
  anchors and fitted back to a rigid pose (Kabsch). For a planar base and a planar
  platform the mirror image is itself a mode, so Newton lands on it in a step or two;
  for other platforms it is only a start;
- ``local_starts`` nearby starts (:func:`local_starts_around`). Real modes are born in
  pairs where the lengths cross a singularity, so a mode with a small basin usually has
  a partner nearby; on Dietmaier's example the two smallest basins (about 0.15 % and
  0.5 % of the sampled starts) are each other's nearest modes.

The search stops when a round adds no mode and at least ``min_starts`` starts were
sampled; ``n_starts`` caps the sampled starts. With ``early_exit=False`` all
``n_starts`` run in one batch, as earlier versions did.

Coverage and cost: multi-start Newton gives no guarantee of completeness; a mode is
missed when no start falls in its basin of attraction (or near a mode that was found).
On random general platforms (2 to 8 real modes) the smallest basin holds a few per cent
of the starts. The measured times on Dietmaier's example and the completeness against a
20 000-start search on random platforms are in ``benchmarks/results/fk.md``.

Singular poses are reported, not returned: converged starts whose Jacobian
condition number exceeds the solver's limit are counted in ``n_singular``; if no
regular mode exists but singular ones do (an architecturally singular platform
such as Griffis–Duffy, or lengths on a singularity), :func:`solve_all` raises.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation
from scipy.stats import qmc

from kinematics.errors import KinematicsError
from kinematics.forward import FKStatus, ForwardSolver

#: Two converged poses closer than this (max |Δp| in machine sizes (``length_scale``) + |Δq|
#: over quaternion signs) are one mode: the same modes merge whatever the length unit.
DEDUPE_TOL = 1e-6
#: Newton steps allowed per start: far starts need more than a warm start.
MULTISTART_MAX_ITER = 60
#: Sampled starts per round of the early-exit search (a power of two keeps Sobol balanced).
ROUND_STARTS = 512
#: Sampled starts always run before the search may stop.
MIN_STARTS = 1024
#: Starts seeded around each new mode, and their spread: translation as a fraction of the
#: mean strut length, rotation [rad].
LOCAL_STARTS = 16
LOCAL_SPREAD = 0.1


@dataclass(frozen=True)
class AssemblyModes:
    """Distinct regular solutions of one forward-kinematics problem.

    Attributes
    ----------
    poses : (k, 7) array
        XYZQUAT T_base_platform of each mode (``qw >= 0``), sorted by height z.
    condition : (k,) array
        Frobenius condition number of the IK Jacobian at each mode.
    hits : (k,) array
        Number of starts that converged to each mode (a measure of its basin).
    n_starts, n_converged, n_singular : int
        Starts tried (sampled and mirror), starts that converged, converged starts at a
        singular pose.
    """

    poses: np.ndarray
    condition: np.ndarray
    hits: np.ndarray
    n_starts: int
    n_converged: int
    n_singular: int

    @property
    def count(self) -> int:
        """Number of distinct regular modes found."""
        return int(self.poses.shape[0])


def _starts_from(solver: ForwardSolver, lengths: np.ndarray, rot: Rotation,
                 u: np.ndarray) -> np.ndarray:
    a, b = solver.anchors.base_anchors, solver.anchors.platform_anchors
    k = int(np.argmin(lengths))
    p = a[k] - rot.apply(np.array(b[k])) + lengths[k] * u
    return np.concatenate([p, rot.as_quat()], axis=1)


def random_starts(
    solver: ForwardSolver, lengths: np.ndarray, n: int, rng: np.random.Generator
) -> np.ndarray:
    """Starts (n, 7) XYZQUAT: random rotation, shortest strut already at its length."""
    rot = Rotation.random(n, random_state=rng)
    u = rng.normal(size=(n, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    return _starts_from(solver, lengths, rot, u)


def sobol_starts(solver: ForwardSolver, lengths: np.ndarray, sampler: qmc.Sobol,
                 n: int) -> np.ndarray:
    """Starts (n, 7) XYZQUAT from the next ``n`` points of a 5-d Sobol ``sampler``.

    Three coordinates give a uniform rotation (Shoemake's map of the unit cube onto
    unit quaternions), two a uniform direction ``u`` on the sphere (uniform ``z`` and
    azimuth); the shortest strut then has its length, as in :func:`random_starts`.
    """
    with warnings.catch_warnings():
        # a round that is not a power of two (the last one under the cap) is still
        # well spread; the balance warning would only be noise
        warnings.filterwarnings("ignore", "The balance properties", UserWarning)
        s = sampler.random(n)
    r1, r2 = np.sqrt(1.0 - s[:, 0]), np.sqrt(s[:, 0])
    t1, t2 = 2 * np.pi * s[:, 1], 2 * np.pi * s[:, 2]
    quat = np.stack([r1 * np.sin(t1), r1 * np.cos(t1), r2 * np.sin(t2), r2 * np.cos(t2)], axis=1)
    z, phi = 2.0 * s[:, 3] - 1.0, 2 * np.pi * s[:, 4]
    rho = np.sqrt(1.0 - z**2)
    u = np.stack([rho * np.cos(phi), rho * np.sin(phi), z], axis=1)
    return _starts_from(solver, lengths, Rotation.from_quat(quat), u)


def mirror_starts(solver: ForwardSolver, poses: np.ndarray) -> np.ndarray:
    """For each pose (m, 7), the rigid pose (m, 7) nearest its mirror image in the base plane.

    The platform anchors are placed by the pose, reflected through the least-squares
    plane of the base anchors and fitted back to a proper rigid motion (Kabsch). When
    base and platform are both planar the fit is exact and the result is an assembly
    mode with the same lengths.
    """
    a, b = solver.anchors.base_anchors, solver.anchors.platform_anchors
    centre = a.mean(axis=0)
    normal = np.linalg.svd(a - centre)[2][-1]
    rot = Rotation.from_quat(poses[:, 3:])
    world = poses[:, None, :3] + np.einsum("mij,kj->mki", rot.as_matrix(), b)
    world -= 2.0 * ((world - centre) @ normal)[..., None] * normal
    b_c = b - b.mean(axis=0)
    w_mean = world.mean(axis=1)
    H = np.einsum("ki,mkj->mij", b_c, world - w_mean[:, None, :])
    U, _, Vt = np.linalg.svd(H)
    d = np.sign(np.linalg.det(np.einsum("mji,mkj->mik", Vt, U)))
    D = np.zeros((len(poses), 3, 3))
    D[:, 0, 0] = D[:, 1, 1] = 1.0
    D[:, 2, 2] = d
    R = np.einsum("mji,mjk,mlk->mil", Vt, D, U)
    p = w_mean - np.einsum("mij,j->mi", R, b.mean(axis=0))
    return np.concatenate([p, Rotation.from_matrix(R).as_quat()], axis=1)


def local_starts_around(poses: np.ndarray, k: int, sigma_m: float, sigma_rad: float,
                        rng: np.random.Generator) -> np.ndarray:
    """``k`` starts (m k, 7) around each pose (m, 7): Gaussian offsets, local frame.

    Real modes are born in pairs where the lengths cross a singularity, so a mode with a
    small basin usually has its partner nearby; starts around every found mode find it.
    """
    P = np.repeat(poses, k, axis=0)
    rot = Rotation.from_quat(P[:, 3:]) * Rotation.from_rotvec(
        rng.normal(scale=sigma_rad, size=(len(P), 3)))
    return np.concatenate([P[:, :3] + rng.normal(scale=sigma_m, size=(len(P), 3)),
                           rot.as_quat()], axis=1)


def _canonical(poses: np.ndarray) -> np.ndarray:
    q = np.where(poses[:, 6:7] < 0, -poses[:, 3:], poses[:, 3:])
    return np.concatenate([poses[:, :3], q], axis=1)


def _distances(canon: np.ndarray, reps: np.ndarray, scale: float = 1.0) -> np.ndarray:
    """(n, m) mode distance (see ``DEDUPE_TOL``) between canonical rows and representatives.

    Translations count in units of the machine's size ``scale`` [m], so the
    same tolerance merges the same modes whatever the model's length unit.
    """
    dp = np.abs(canon[:, None, :3] - reps[None, :, :3]).max(axis=2) / scale
    dq = np.minimum(np.abs(canon[:, None, 3:] - reps[None, :, 3:]).max(axis=2),
                    np.abs(canon[:, None, 3:] + reps[None, :, 3:]).max(axis=2))
    return dp + dq


def _dedupe(poses: np.ndarray, tol: float, reps: np.ndarray | None = None,
            scale: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """Representatives (m, 7), extending ``reps``, and the representative index of every row."""
    canon = _canonical(poses)
    key = canon.copy()
    key[:, :3] /= scale
    # converged rows of one mode agree to round-off: snapping to a grid far finer than
    # ``tol`` leaves a few distinct rows per mode, which the greedy clustering below merges
    _, first, inverse = np.unique(np.round(key / (0.01 * tol)), axis=0, return_index=True,
                                  return_inverse=True)
    unique = canon[first]
    reps = np.empty((0, 7)) if reps is None else reps
    labels = np.full(len(unique), -1, dtype=np.int64)
    if len(reps) and len(unique):
        d = _distances(unique, reps, scale)
        j = d.argmin(axis=1)
        near = d[np.arange(len(unique)), j] < tol
        labels[near] = j[near]
    new = [reps]
    m = len(reps)
    while (free := np.flatnonzero(labels < 0)).size:
        rep = unique[free[0]]
        labels[free[_distances(unique[free], rep[None], scale)[:, 0] < tol]] = m
        new.append(rep[None])
        m += 1
    return np.concatenate(new, axis=0), labels[inverse.reshape(-1)]


def _raise_none(solver: ForwardSolver, L: np.ndarray, n_tried: int, singular_kappa: np.ndarray,
                max_iter: int) -> None:
    if singular_kappa.size:
        raise KinematicsError(
            f"lengths {np.array2string(L, precision=6)} m: all {singular_kappa.size} "
            f"converged starts end at singular poses (condition number >= "
            f"{float(np.nanmin(singular_kappa)):.3g} > limit {solver.max_condition:.3g}); "
            "the platform is singular here (architecturally singular?)"
        )
    raise KinematicsError(
        f"lengths {np.array2string(L, precision=6)} m: none of {n_tried} starts converged "
        f"within {max_iter} steps; no real assembly mode found"
    )


def solve_all(
    solver: ForwardSolver,
    lengths: np.ndarray,
    *,
    n_starts: int = 20_000,
    seed: int = 0,
    max_iter: int = MULTISTART_MAX_ITER,
    dedupe_tol: float = DEDUPE_TOL,
    early_exit: bool = True,
    sampler: str = "sobol",
    round_starts: int = ROUND_STARTS,
    min_starts: int = MIN_STARTS,
    local_starts: int = LOCAL_STARTS,
    local_spread: float = LOCAL_SPREAD,
) -> AssemblyModes:
    """Enumerate the real assembly modes for strut lengths (6,) [m] by multi-start Newton.

    Parameters
    ----------
    solver : ForwardSolver
        Supplies the geometry (from the model), stroke check and thresholds.
    lengths : (6,) array
        Strut lengths [m].
    n_starts, seed : int
        Largest number of sampled starts (all of them without ``early_exit``) and the seed
        of their generator (the Sobol scrambling or the random draws).
    max_iter : int
        Newton steps per start.
    dedupe_tol : float
        Poses within this distance (see ``DEDUPE_TOL``) are the same mode.
    early_exit : bool
        Run ``round_starts`` sampled starts per round, plus mirror-image and
        ``local_starts`` nearby starts around each mode the previous round found, and stop
        once a round adds no mode and ``min_starts`` were sampled (see the module
        docstring). False: one batch of ``n_starts`` sampled starts.
    sampler : {"sobol", "random"}
        :func:`sobol_starts` or :func:`random_starts` (the independent draws of earlier
        versions; with ``early_exit=False`` the modes of those versions).
    local_spread : float
        Spread of the nearby starts: translation as a fraction of the mean strut length,
        rotation [rad] (see :func:`local_starts_around`).

    Raises
    ------
    KinematicsError
        A length is non-finite or outside the stroke; no start converged (no real solution
        found); or every converged start ended at a singular pose.
    """
    L = solver.check_lengths(lengths)
    if sampler not in ("sobol", "random"):
        raise KinematicsError(f"sampler: {sampler!r}; expected 'sobol' or 'random'")
    if n_starts < 1 or round_starts < 1:
        raise KinematicsError(f"n_starts = {n_starts}, round_starts = {round_starts}; "
                              "expected >= 1 each")
    if sampler == "sobol":
        sobol = qmc.Sobol(d=5, scramble=True, seed=np.random.default_rng(seed))
        draw = lambda n: sobol_starts(solver, L, sobol, n)  # noqa: E731
    else:
        rng = np.random.default_rng(seed)
        draw = lambda n: random_starts(solver, L, n, rng)  # noqa: E731
    rng_local = np.random.default_rng([seed, 1])
    reps, hits, cond_sum = np.empty((0, 7)), np.zeros(0, dtype=np.int64), np.zeros(0)
    seeded = np.empty((0, 7))  # mirror and nearby starts around the last round's new modes
    n_sampled = n_tried = n_conv = 0
    singular_kappa: list[np.ndarray] = []
    while n_sampled < n_starts:
        n_new = min(n_starts - n_sampled, round_starts if early_exit else n_starts)
        starts = np.concatenate([draw(n_new), seeded])
        res = solver.solve_batch(np.broadcast_to(L, (len(starts), 6)), starts,
                                 max_iter=max_iter, check_jump=False)
        n_sampled += n_new
        n_tried += len(starts)
        singular = res.status == FKStatus.SINGULAR
        n_conv += int(np.count_nonzero(res.ok | singular))
        singular_kappa.append(res.condition[singular])
        m_before = len(reps)
        reps, labels = _dedupe(res.poses[res.ok], dedupe_tol, reps, solver.anchors.length_scale)
        grow = len(reps) - m_before
        hits = np.r_[hits, np.zeros(grow, dtype=np.int64)] + np.bincount(labels, minlength=len(reps))
        cond_sum = np.r_[cond_sum, np.zeros(grow)] + np.bincount(
            labels, weights=res.condition[res.ok], minlength=len(reps))
        if grow == 0 and n_sampled >= min_starts:
            break
        found = reps[m_before:]
        seeded = np.concatenate([
            mirror_starts(solver, found),
            local_starts_around(found, local_starts, local_spread * float(L.mean()),
                                local_spread, rng_local)])
    if not len(reps):
        _raise_none(solver, L, n_tried, np.concatenate(singular_kappa), max_iter)
    order = np.argsort(reps[:, 2], kind="stable")
    # mean κ_F over the hits: they agree to round-off, any of them would do
    cond = cond_sum / hits
    return AssemblyModes(reps[order], cond[order], hits[order], n_tried, n_conv,
                         int(sum(k.size for k in singular_kappa)))
