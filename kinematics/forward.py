"""Forward kinematics: strut lengths -> platform pose, by Newton's method on SE(3).

The unknown is a local increment ``ξ = [v, ω]`` of the platform pose,
``T = T0 · exp6(ξ)``. The loop-closure residual of leg ``i`` is
``r_i = |p + R b_i - a_i| - L_i`` (``L_i`` the anchor-to-anchor strut length, i.e.
the prismatic joint value plus ``ModelAnchors.length_offset``) with the anchors read from
the Pinocchio model (:mod:`kinematics.model_anchors`); its Jacobian with respect
to ``ξ`` is the IK Jacobian ``J_lengths_pose`` (row ``i`` = ``[Rᵀn_i, b_i × Rᵀn_i]``,
``n_i`` the unit strut direction). Each Newton step solves ``J δ = -r`` and moves
``T ← T · exp6(δ)`` (to first order: a cheaper retraction keeps quadratic convergence);
the steps are unrolled a fixed number of times inside one
CasADi function (:mod:`kinematics.forward_codegen`), which is compiled to C when a
compiler exists, and the Python loop only re-enters it if the residual has not yet
converged. The batch form maps the same function over rows with threads.

Failure is explicit. A single solve raises :class:`KinematicsError`; a batch sets a
per-row :class:`FKStatus`. The thresholds are relative to the machine's length scale ``ℓ``
(:func:`kinematics.model_anchors.anchor_length_scale`, the mean anchor radius), so that a
model in mm behaves exactly as the same model in m; the solver's attributes hold them in
the model's own length unit (module constants, overridable per solver):

- ``RESIDUAL_TOL`` = 1e-12 ℓ: max |r_i| for convergence, far below any sensor
  resolution yet ~10⁴ above the round-off of a length of the machine's size.
- ``MAX_CONDITION`` = 1e6: limit on the Frobenius condition number
  ``κ_F = ‖J‖_F ‖J⁻¹‖_F`` of the dimensionless IK Jacobian at the solution (J in ℓ/ℓ and
  ℓ/rad; ``κ₂ ≤ κ_F ≤ 6 κ₂``). Beyond it a length error of 1e-6 ℓ may move the pose by ~ℓ
  or 1 rad: the pose is not trusted.
- ``MAX_JUMP`` = (1 ℓ, 1.0 rad): the solution may not lie further than this from
  the guess (translation distance, rotation angle); Newton from a guess far from any solution may
  otherwise land on another assembly mode and return it as if it were the one sought.
- ``MAX_ITER`` = 40 Newton steps in total.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from estimation.errors import ConfigError
from kinematics.errors import KinematicsError
from kinematics.forward_codegen import NewtonRunner, newton_functions
from kinematics.model_anchors import DEFAULT_CLOSURES, ModelAnchors, read_model_anchors

#: Convergence tolerance on the length residual [length scales ℓ].
RESIDUAL_TOL = 1e-12
MAX_CONDITION = 1e6
#: Largest accepted distance from the guess [length scales ℓ, rad].
MAX_JUMP = (1.0, 1.0)
MAX_ITER = 40
#: Largest meaningful ``max_condition``: κ_F saturates near sqrt(36 / RIDGE) ≈ 6e7.
MAX_CONDITION_LIMIT = 1e7


class FKStatus(enum.IntEnum):
    """Per-row outcome of a batched forward-kinematics solve."""

    OK = 0
    NONFINITE_INPUT = 1
    OUT_OF_STROKE = 2
    NOT_CONVERGED = 3
    SINGULAR = 4
    JUMP = 5


@dataclass(frozen=True)
class ForwardResult:
    """One forward-kinematics solution.

    Attributes
    ----------
    pose : pinocchio.SE3
        T_base_platform.
    iterations : int
        Newton steps taken until the residual met the tolerance.
    residual : float
        Max |length residual| at the solution [m].
    condition : float
        Frobenius condition number κ_F of the IK Jacobian at the solution.
    """

    pose: pin.SE3
    iterations: int
    residual: float
    condition: float

    @property
    def xyzquat(self) -> np.ndarray:
        """``pose`` as XYZQUAT (7,), the batch functions' pose type."""
        return pin.SE3ToXYZQUAT(self.pose)


@dataclass(frozen=True)
class BatchResult:
    """Batched forward kinematics, one row per set of six lengths.

    ``poses`` (N, 7) XYZQUAT T_base_platform, NaN in rows whose ``status`` is not OK;
    ``status`` (N,) :class:`FKStatus` codes; ``iterations`` (N,); ``residuals`` (N,) [m];
    ``condition`` (N,) κ_F (NaN where not solved).
    """

    poses: np.ndarray
    status: np.ndarray
    iterations: np.ndarray
    residuals: np.ndarray
    condition: np.ndarray

    @property
    def ok(self) -> np.ndarray:
        """(N,) bool: rows holding a trusted pose."""
        return self.status == FKStatus.OK

    def as_se3(self) -> list[pin.SE3 | None]:
        """``poses`` as a list of ``pinocchio.SE3`` (None in rows that are not OK)."""
        return [pin.XYZQUATToSE3(x) if ok else None for x, ok in zip(self.poses, self.ok, strict=True)]


def mid_stroke_pose(anchors: ModelAnchors) -> np.ndarray:
    """XYZQUAT (7,) of an untilted pose above the base whose mean strut length is mid-stroke.

    A default start and home pose when the caller gives none.
    """
    # an unlimited stroke (length_max stored as 1e300) is taken as 4 length scales long
    lo = np.maximum(anchors.length_min, 0.0)
    hi = np.where(anchors.length_max >= 1e299, lo + 4 * anchors.length_scale, anchors.length_max)
    target = float(np.mean((lo + hi) / 2))
    xy = anchors.base_anchors.mean(axis=0) - anchors.platform_anchors.mean(axis=0)
    planar = anchors.platform_anchors + xy - anchors.base_anchors
    # mean_i sqrt(h_i² + (z + dz_i)²) = target, monotonic in z above the base: bisection
    lo, hi = 0.0, target + float(np.abs(planar[:, 2]).max())
    for _ in range(200):
        z = 0.5 * (lo + hi)
        planar_z = planar + np.array([0.0, 0.0, z])
        if np.linalg.norm(planar_z, axis=1).mean() < target:
            lo = z
        else:
            hi = z
    return np.array([xy[0], xy[1], xy[2] + 0.5 * (lo + hi), 0.0, 0.0, 0.0, 1.0])


def _as_xyzquat(pose: pin.SE3 | np.ndarray, name: str) -> np.ndarray:
    if isinstance(pose, pin.SE3):
        return pin.SE3ToXYZQUAT(pose)
    x = np.asarray(pose, dtype=float)
    if x.shape != (7,) or not np.all(np.isfinite(x)):
        raise KinematicsError(f"{name}: expected a finite (7,) XYZQUAT or pinocchio.SE3, got {x!r}")
    n = float(np.linalg.norm(x[3:]))
    if abs(n - 1.0) > 1e-6:
        raise KinematicsError(f"{name}: quaternion norm {n:.9g}; expected 1 within 1e-6")
    return np.concatenate([x[:3], x[3:] / n])


@dataclass
class ForwardSolver:
    """Forward kinematics of one hexapod, warm-started from its last solution.

    The description (``anchors``, thresholds) is fixed; the only state is
    ``last_pose``, the start of the next :meth:`solve`. Build with
    :meth:`from_model` so the anchors come from the Pinocchio model.

    Parameters
    ----------
    anchors : ModelAnchors
        Closure geometry (from :func:`read_model_anchors`).
    home : pinocchio.SE3 or (7,) XYZQUAT, optional
        Start pose of the first solve and after :meth:`reset`; default :func:`mid_stroke_pose`.
    residual_tol : float, optional
        Convergence tolerance on the length residual [model length unit]; default
        ``RESIDUAL_TOL · ℓ``.
    max_jump : (float, float), optional
        Largest distance of the solution from its guess [model length unit, rad]; default
        ``(MAX_JUMP[0] · ℓ, MAX_JUMP[1])``.
    max_condition, max_iter :
        Failure thresholds, see the module docstring (κ_F is dimensionless).
    compile : bool or None
        Compile the Newton function to C (None: when a C compiler is found).
    n_threads : int or None
        Threads of the batched solve (None: one per CPU).
    """

    anchors: ModelAnchors
    home: pin.SE3 | np.ndarray | None = None
    residual_tol: float | None = None
    max_condition: float = MAX_CONDITION
    max_jump: tuple[float, float] | None = None
    max_iter: int = MAX_ITER
    compile: bool | None = None
    n_threads: int | None = None
    last_pose: np.ndarray = field(init=False, repr=False)
    _runner: NewtonRunner = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if not 1.0 <= self.max_condition <= MAX_CONDITION_LIMIT:
            raise ConfigError(
                f"max_condition: {self.max_condition:g}; expected in [1, {MAX_CONDITION_LIMIT:g}] "
                "(the ridge of the Newton normal equations caps κ_F near 6e7)"
            )
        ell = self.anchors.length_scale
        if self.residual_tol is None:
            self.residual_tol = RESIDUAL_TOL * ell
        if self.max_jump is None:
            self.max_jump = (MAX_JUMP[0] * ell, MAX_JUMP[1])
        self.max_jump = (float(self.max_jump[0]), float(self.max_jump[1]))
        if not (self.residual_tol > 0 and self.max_jump[0] > 0 and self.max_jump[1] > 0):
            raise ConfigError(
                f"residual_tol, max_jump: {self.residual_tol!r}, {self.max_jump!r}; expected > 0"
            )
        home = mid_stroke_pose(self.anchors) if self.home is None else self.home
        self.home = _as_xyzquat(home, "home")
        self._runner = NewtonRunner(newton_functions(self.anchors, compile=self.compile),
                                    self.n_threads)
        self.last_pose = self.home.copy()

    @classmethod
    def from_model(
        cls,
        model: pin.Model,
        closures: tuple[tuple[str, str], ...] = DEFAULT_CLOSURES,
        **kwargs: object,
    ) -> ForwardSolver:
        """Solver on the anchors read from ``model`` (see :func:`read_model_anchors`)."""
        return cls(read_model_anchors(model, closures), **kwargs)  # type: ignore[arg-type]

    @property
    def compiled(self) -> bool:
        """True when the Newton function runs as compiled C code."""
        return self._runner.fns.compiled

    def reset(self, pose: pin.SE3 | np.ndarray | None = None) -> None:
        """Set the warm start to ``pose`` (default: the home pose)."""
        self.last_pose = self.home.copy() if pose is None else _as_xyzquat(pose, "pose")

    # -- checks -----------------------------------------------------------------
    def check_lengths(self, lengths: np.ndarray) -> np.ndarray:
        """Return ``lengths`` (6,) as floats, or raise ``KinematicsError`` naming the bad leg."""
        L = np.asarray(lengths, dtype=float)
        if L.shape != (6,):
            raise KinematicsError(f"lengths: shape {L.shape}; expected (6,) in m")
        lo, hi = self.anchors.length_min, self.anchors.length_max
        if (L >= lo).all() and (L <= hi).all():  # also False for NaN
            return L
        for i in range(6):
            if not np.isfinite(L[i]):
                raise KinematicsError(f"lengths[{i}] (leg {i + 1}): {L[i]}; expected finite m")
            if not lo[i] <= L[i] <= hi[i]:
                raise KinematicsError(
                    f"lengths[{i}] (leg {i + 1}) = {L[i]:.9g} m outside the stroke "
                    f"[{lo[i]:.9g}, {hi[i]:.9g}] m"
                )
        return L  # pragma: no cover - unreachable: one of the checks above failed

    # -- single -----------------------------------------------------------------
    def solve(
        self, lengths: np.ndarray, guess: pin.SE3 | np.ndarray | None = None
    ) -> ForwardResult:
        """Pose T_base_platform for six strut lengths (6,) [m].

        Starts from ``guess`` or, by default, the last solution; on success the result
        becomes the next warm start.

        Raises
        ------
        KinematicsError
            Non-finite or out-of-stroke length, no convergence within ``max_iter`` steps,
            a near-singular Jacobian (κ_F > ``max_condition``), or a solution further
            than ``max_jump`` from the guess.
        """
        L = self.check_lengths(lengths)
        x0 = self.last_pose if guess is None else _as_xyzquat(guess, "guess")
        x, iterations, residual, kappa, jump = self._runner.solve_single(
            x0, L, self.residual_tol, self.max_iter
        )
        if not np.isfinite(residual) or residual > self.residual_tol:
            raise KinematicsError(
                f"lengths {np.array2string(L, precision=6)} m: Newton did not converge in "
                f"{self.max_iter} steps (residual {residual:.3g} m > tol {self.residual_tol:.3g} "
                "m); the lengths may be unreachable or the guess too far"
            )
        if not kappa <= self.max_condition:
            raise KinematicsError(
                f"lengths {np.array2string(L, precision=6)} m: Jacobian condition number "
                f"{kappa:.3g} > limit {self.max_condition:.3g} (near-singular pose)"
            )
        if jump[0] > self.max_jump[0] or jump[1] > self.max_jump[1]:
            raise KinematicsError(
                f"lengths {np.array2string(L, precision=6)} m: solution lies {jump[0]:.3g} m / "
                f"{jump[1]:.3g} rad from the guess; limit {self.max_jump[0]:g} m / "
                f"{self.max_jump[1]:g} rad (possibly another assembly mode)"
            )
        self.last_pose = x
        return ForwardResult(pin.XYZQUATToSE3(x), iterations, residual, kappa)

    # -- batch ------------------------------------------------------------------
    def track(self, lengths: np.ndarray, start: pin.SE3 | np.ndarray | None = None
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """FK of consecutive rows (a trajectory), each from the last: poses, ``J⁻¹``, ok.

        ``lengths`` ``(N, 6)`` [m]; ``start`` the first row's guess (default
        home). Returns XYZQUAT ``(N, 7)``, the inverse IK Jacobians
        ``dξ/dL`` ``(N, 6, 6)`` (as :func:`kinematics.fk_jacobian`) and ``(N,)``
        ok (failed rows NaN). Two compiled Newton steps a row
        (:mod:`kinematics.forward_track`); the full solver where they do not converge.
        """
        from kinematics.forward_track import track

        L = np.asarray(lengths, dtype=float)
        if L.ndim != 2 or L.shape[1] != 6:
            raise KinematicsError(f"lengths: shape {L.shape}; expected (N, 6) in m")
        x0 = self.home if start is None else _as_xyzquat(start, "start")
        return track(self, L, x0)

    def _track_scan(self):  # type: ignore[no-untyped-def]
        if not hasattr(self, "_track"):
            from kinematics.forward_track import track_scan

            self._track = track_scan(self.anchors, compile=self.compiled)
        return self._track

    def solve_batch(
        self,
        lengths: np.ndarray,
        guess: pin.SE3 | np.ndarray | list[pin.SE3] | None = None,
        *,
        max_iter: int | None = None,
        check_jump: bool = True,
    ) -> BatchResult:
        """Poses (N, 7) XYZQUAT for lengths (N, 6) [m], in one threaded call.

        Every row starts from ``guess``: one pose (SE3 or (7,)) for all rows, an (N, 7) array
        or a list of N SE3, or by default the home pose. Does not touch the warm start of :meth:`solve`.
        Failed rows get NaN poses and a non-OK ``status``; nothing is raised for them.
        ``max_iter`` overrides the solver's step budget; ``check_jump=False`` accepts
        solutions however far from their start (multi-start search, :func:`solve_all`).
        """
        L = np.asarray(lengths, dtype=float)
        if L.ndim != 2 or L.shape[1] != 6:
            raise KinematicsError(f"lengths: shape {L.shape}; expected (N, 6) in m")
        n = L.shape[0]
        if guess is None:
            x0 = np.broadcast_to(self.home, (n, 7))
        elif isinstance(guess, pin.SE3) or np.shape(guess) == (7,):
            x0 = np.broadcast_to(_as_xyzquat(guess, "guess"), (n, 7))
        elif isinstance(guess, list | tuple) and guess and isinstance(guess[0], pin.SE3):
            x0 = np.stack([_as_xyzquat(T, "guess") for T in guess])
            if x0.shape != (n, 7):
                raise KinematicsError(f"guess: {len(guess)} poses; expected 1 or {n}")
        else:
            x0 = np.asarray(guess, dtype=float)
            if x0.shape != (n, 7):
                raise KinematicsError(f"guess: shape {x0.shape}; expected (7,) or ({n}, 7)")
        status = np.full(n, FKStatus.OK, dtype=np.int8)
        finite = np.isfinite(L).all(axis=1) & np.isfinite(x0).all(axis=1)
        status[~finite] = FKStatus.NONFINITE_INPUT
        with np.errstate(invalid="ignore"):
            inside = ((L >= self.anchors.length_min) & (L <= self.anchors.length_max)).all(axis=1)
        status[finite & ~inside] = FKStatus.OUT_OF_STROKE
        rows = np.flatnonzero(status == FKStatus.OK)
        x, iters, res, kappa, jump = self._runner.solve_batch(
            x0[rows], L[rows], self.residual_tol, self.max_iter if max_iter is None else max_iter
        )
        bad = ~(res <= self.residual_tol)
        st = np.full(rows.size, FKStatus.OK, dtype=np.int8)
        if check_jump:
            far = (jump[:, 0] > self.max_jump[0]) | (jump[:, 1] > self.max_jump[1])
            st[far] = FKStatus.JUMP
        st[~(kappa <= self.max_condition)] = FKStatus.SINGULAR
        st[bad] = FKStatus.NOT_CONVERGED
        status[rows] = st
        poses = np.full((n, 7), np.nan)
        out_iter = np.zeros(n, dtype=np.int32)
        out_res = np.full(n, np.nan)
        out_kappa = np.full(n, np.nan)
        good = st == FKStatus.OK
        x[:, 3:] *= np.where(x[:, 6:7] < 0, -1.0, 1.0)  # qw >= 0, as everywhere in the project
        poses[rows[good]] = x[good]
        out_iter[rows] = iters
        out_res[rows] = res
        out_kappa[rows] = kappa
        return BatchResult(poses, status, out_iter, out_res, out_kappa)
