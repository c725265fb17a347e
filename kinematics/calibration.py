"""Geometric calibration of a hexapod from reference TCP poses (or positions) and encoder lengths.

Nonlinear least squares (``scipy.optimize.least_squares``, Levenberg-Marquardt
with the analytic Jacobian) on the whitened IK or FK residual of
:mod:`kinematics.calibration_model`, over the gauge-respecting corrections of
the 48 (positions only: 45) parameters; identifiability and pose selection
in :mod:`kinematics.calibration_identifiability`. The parameter covariance
is ``S N (J_z^T J_z)^-1 N^T S`` with ``J_z`` the whitened, scaled (``S``),
gauge-reduced (``N``) Jacobian at the solution: it comes from the stated
instrument and encoder noise, not from the fit's scatter (the reduced
chi-square says whether that noise was right).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares

from estimation.errors import DataError
from kinematics.calibration_identifiability import (
    Identifiability,
    ParameterScales,
    PoseSelection,
    identifiability,
    select_poses,
)
from kinematics.calibration_model import (
    PARAMETER_NAMES,
    TCP_ROTATION,
    KinematicParameters,
    fk_jacobians,
    fk_residual,
    gauge_basis,
    ik_residual,
    whitening,
)
from kinematics.sensitivity import N_PARAMETERS

RESIDUALS = ("ik", "fk")


@dataclass(frozen=True)
class ReferenceNoise:
    """Standard deviations of the data: encoders [m], instrument position [m] and orientation [rad].

    ``position_std_m`` is a scalar or one value per pose ``(N,)`` (a laser
    tracker's uncertainty grows with range); ``orientation_std_rad`` is used
    only with reference orientations.
    """

    encoder_std_m: float
    position_std_m: float | np.ndarray
    orientation_std_rad: float = 0.0

    def __post_init__(self) -> None:
        pos = np.asarray(self.position_std_m, dtype=float)
        for name, value in (("encoder_std_m", np.asarray(self.encoder_std_m)), ("position_std_m", pos),
                            ("orientation_std_rad", np.asarray(self.orientation_std_rad))):
            if not (np.all(np.isfinite(value)) and np.all(value >= 0)):
                raise DataError(f"ReferenceNoise.{name}: {value!r}; expected finite values >= 0")

    def position_var(self, n: int) -> np.ndarray:
        """Position variance per pose ``(n,)`` [m^2]."""
        return np.broadcast_to(np.asarray(self.position_std_m, dtype=float) ** 2, (n,)).copy()


def free_mask(*, positions_only: bool) -> np.ndarray:
    """Parameters (48,) a calibration estimates: all, or all but the TCP rotation from positions."""
    free = np.ones(N_PARAMETERS, dtype=bool)
    if positions_only:
        free[TCP_ROTATION] = False
    return free


def _whitened(params: KinematicParameters, reference: np.ndarray, encoders: np.ndarray,
              noise: ReferenceNoise, residual: str, guess: np.ndarray | None):
    """Residual (N, k), Jacobian (N, k, 48), whitening (N, k, k) and FK poses (or None)."""
    n = encoders.shape[0]
    var_p = noise.position_var(n)
    if residual == "ik":
        r, J, J_meas = ik_residual(params, reference, encoders)
        cov = np.zeros((n, 6, 6))
        cov[:, [0, 1, 2], [0, 1, 2]] = var_p[:, None]
        cov[:, [3, 4, 5], [3, 4, 5]] = noise.orientation_std_rad ** 2
        Linv = whitening(J_meas, cov, np.full((n, 6), noise.encoder_std_m ** 2))
        return r, J, Linv, None
    r, J, J_L, platform = fk_residual(params, reference, encoders, guess)
    k = r.shape[1]
    direct = np.concatenate([np.repeat(var_p[:, None], 3, axis=1),
                             np.full((n, k - 3), noise.orientation_std_rad ** 2)], axis=1)
    Linv = whitening(J_L, np.broadcast_to(noise.encoder_std_m ** 2 * np.eye(6), (n, 6, 6)), direct)
    return r, J, Linv, platform


@dataclass(frozen=True, eq=False)
class CalibrationResult:
    """Outcome of :func:`calibrate`.

    Attributes
    ----------
    nominal, parameters : KinematicParameters
        The machine before and after calibration.
    correction : ndarray, shape (48,)
        ``parameters = nominal.corrected(correction)`` (zero where not ``free``).
    covariance : ndarray, shape (48, 48)
        Of the identified parameters (zero rows where not ``free``) [m^2, rad^2].
    free : ndarray of bool, shape (48,)
        Parameters that were estimated.
    report : Identifiability
        SVD, O1 and unidentified combinations at the solution.
    residual : str
        ``"ik"`` or ``"fk"``.
    position_rms_m, orientation_rms_rad : float
        RMS of the TCP residual after calibration (FK of the encoders; NaN
        orientation when positions only), radial [m] and per-axis [rad].
    chi2_per_dof : float
        Whitened sum of squares over (measurements - parameters); about 1 when
        the stated noise is right.
    n_poses, n_evaluations : int
        Poses used and residual evaluations of the solver.
    """

    nominal: KinematicParameters
    parameters: KinematicParameters
    correction: np.ndarray
    covariance: np.ndarray
    free: np.ndarray
    report: Identifiability
    residual: str
    position_rms_m: float
    orientation_rms_rad: float
    chi2_per_dof: float
    n_poses: int
    n_evaluations: int
    names: tuple[str, ...] = field(default=PARAMETER_NAMES)

    @property
    def std(self) -> np.ndarray:
        """Standard deviations (48,) of the parameters [m, rad] (0 where not free)."""
        return np.sqrt(np.clip(np.diag(self.covariance), 0.0, None))

    @property
    def positions_only(self) -> bool:
        """True when the TCP rotation was not estimated."""
        return not self.free[TCP_ROTATION].all()


def check_pose_count(n_poses: int, rows_per_pose: int, n_parameters: int) -> None:
    """Raise ``DataError`` when ``n_poses`` cannot determine ``n_parameters`` (gauge-free) parameters."""
    needed = int(np.ceil(n_parameters / rows_per_pose))
    if n_poses < needed:
        raise DataError(
            f"reference: {n_poses} poses give {n_poses * rows_per_pose} equations for {n_parameters} "
            f"identifiable parameters; expected at least {needed} poses (more, well spread, in practice)"
        )


def calibrate(
    nominal: KinematicParameters,
    encoders: np.ndarray,
    reference: np.ndarray,
    noise: ReferenceNoise,
    *,
    residual: str | None = None,
    scales: ParameterScales | None = None,
    guess: np.ndarray | None = None,
    prior: bool = False,
    max_nfev: int = 100,
) -> CalibrationResult:
    """Identify the kinematic parameters from ``N`` reference measurements.

    Parameters
    ----------
    nominal : KinematicParameters
        Start point and gauge (the platform frame is the nominal anchors').
    encoders : ndarray, shape (N, 6)
        Encoder lengths at each pose [m].
    reference : ndarray, shape (N, 3) or (N, 7)
        Measured TCP positions [m] or XYZQUAT poses, in the base (instrument) frame.
    noise : ReferenceNoise
        Encoder and instrument standard deviations.
    residual : {"ik", "fk"} or None
        Residual model; default ``"ik"`` with orientations, ``"fk"`` with positions only
        (the IK residual needs orientations).
    scales : ParameterScales, optional
        Prior scales of the corrections (column scaling and the identifiability threshold).
    guess : ndarray, shape (N, 7), optional
        Platform poses to start the FK residual's Newton solves from; default
        the nominal platform pose of each reference pose, or, from positions
        only, the reference position less the TCP offset with an untilted platform.
    prior : bool
        Add the scales as a zero-mean Gaussian prior on the corrections (a MAP
        estimate): combinations the poses barely see stay near nominal instead
        of wandering by ``scale / sigma``; well-seen ones are unaffected. The
        covariance then includes the prior. Off by default: data only.
    max_nfev : int
        Cap on residual evaluations.

    Raises
    ------
    DataError
        Shapes or non-finite values, too few poses, or a pose set that leaves a
        combination of parameters unidentified (the message names them).
    KinematicsError
        Forward kinematics fails at a pose (FK residual).
    """
    enc = np.asarray(encoders, dtype=float)
    ref = np.asarray(reference, dtype=float)
    if enc.ndim != 2 or enc.shape[1] != 6 or ref.ndim != 2 or ref.shape[1] not in (3, 7) \
            or ref.shape[0] != enc.shape[0]:
        raise DataError(f"encoders {enc.shape}, reference {ref.shape}: expected (N, 6) and (N, 3) or (N, 7)")
    for name, arr in (("encoders", enc), ("reference", ref)):
        if not np.all(np.isfinite(arr)):
            row = int(np.argwhere(~np.isfinite(arr))[0, 0])
            raise DataError(f"{name}: non-finite value at pose {row + 1}; expected finite m")
    positions_only = ref.shape[1] == 3
    residual = ("fk" if positions_only else "ik") if residual is None else residual
    if residual not in RESIDUALS:
        raise DataError(f"residual: {residual!r}; expected one of {RESIDUALS}")
    if residual == "ik" and positions_only:
        raise DataError("residual 'ik' needs reference orientations; positions only take 'fk'")
    scales = ParameterScales() if scales is None else scales
    free = free_mask(positions_only=positions_only)
    N = gauge_basis(nominal, free)
    S = scales.vector()[free]
    names = tuple(np.array(PARAMETER_NAMES)[free])
    n = enc.shape[0]
    rows = 3 if positions_only else 6
    check_pose_count(n, rows, N.shape[1])

    if guess is None:
        if positions_only:
            guess = np.zeros((n, 7))
            guess[:, :3] = ref - nominal.T_platform_tcp[:3]
            guess[:, 6] = 1.0
        else:
            guess = nominal.platform_poses(ref)
    _, J0, Linv, platform0 = _whitened(nominal, ref, enc, noise, residual, guess)
    state = {"guess": platform0 if platform0 is not None else guess}

    def params_of(z: np.ndarray) -> KinematicParameters:
        g = np.zeros(N_PARAMETERS)
        g[free] = S * (N @ z)
        return nominal.corrected(g)

    def evaluate(z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        params = params_of(z)
        if residual == "ik":
            r, J, _ = ik_residual(params, ref, enc)
        else:
            r, J, _, platform = fk_residual(params, ref, enc, state["guess"])
            state["guess"] = platform
        rw = np.einsum("nij,nj->ni", Linv, r).ravel()
        Jw = np.einsum("nij,njk->nik", Linv, J[:, :, free]).reshape(n * rows, -1)
        return rw, Jw

    Jw0 = np.einsum("nij,njk->nik", Linv, J0[:, :, free]).reshape(n * rows, -1) * S
    report = identifiability(Jw0, N, names)
    if not report.identified:
        listed = "; ".join(c.describe() for c in report.unidentified[:6])
        raise DataError(
            f"reference: the {n} poses leave {len(report.unidentified)} parameter combination(s) "
            f"unidentified: {listed}; add poses that "
            "move and tilt the platform across the workspace"
        )
    cache: dict[bytes, tuple[np.ndarray, np.ndarray]] = {}
    n_z = N.shape[1]

    def cached(z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        # least_squares asks for the residual and the Jacobian at the same point: one FK for both
        key = z.tobytes()
        if key not in cache:
            cache.clear()
            rw, Jw = evaluate(z)
            Jz = (Jw * S) @ N
            if prior:  # the scales are the prior std: ||S^-1 g|| = ||z|| as N has orthonormal columns
                rw, Jz = np.concatenate([rw, z]), np.concatenate([Jz, np.eye(n_z)])
            cache[key] = (rw, Jz)
        return cache[key]

    solution = least_squares(lambda z: cached(z)[0], np.zeros(n_z), jac=lambda z: cached(z)[1],
                             method="lm", max_nfev=max_nfev, xtol=1e-12, ftol=1e-12)
    params = params_of(solution.x)
    rw, Jw = evaluate(solution.x)
    Jz = (Jw * S) @ N
    cov_z = np.linalg.inv(Jz.T @ Jz + (np.eye(n_z) if prior else 0.0))
    cov = np.zeros((N_PARAMETERS, N_PARAMETERS))
    SN = S[:, None] * N
    cov[np.ix_(free, free)] = SN @ cov_z @ SN.T
    final = identifiability(Jw * S, N, names)
    r_fk, _, _, _ = fk_residual(params, ref, enc, state["guess"] if residual == "fk" else
                                params.platform_poses(ref))
    g = np.zeros(N_PARAMETERS)
    g[free] = S * (N @ solution.x)
    dof = max(rw.size - n_z, 1)
    return CalibrationResult(
        nominal=nominal, parameters=params, correction=g, covariance=cov, free=free, report=final,
        residual=residual,
        position_rms_m=float(np.sqrt(np.mean(np.sum(r_fk[:, :3] ** 2, axis=1)))),
        orientation_rms_rad=float(np.sqrt(np.mean(r_fk[:, 3:] ** 2))) if not positions_only else float("nan"),
        chi2_per_dof=float(rw @ rw / dof), n_poses=n, n_evaluations=int(solution.nfev),
    )


def _scaled_design(params: KinematicParameters, platform_poses: np.ndarray, noise: ReferenceNoise,
                   positions_only: bool, scales: ParameterScales | None) -> tuple[np.ndarray, np.ndarray]:
    scales = ParameterScales() if scales is None else scales
    free = free_mask(positions_only=positions_only)
    J, J_L = fk_jacobians(params, platform_poses, positions_only=positions_only)
    n, k = J.shape[:2]
    direct = np.concatenate([np.repeat(noise.position_var(n)[:, None], 3, axis=1),
                             np.full((n, k - 3), noise.orientation_std_rad ** 2)], axis=1)
    Linv = whitening(J_L, np.broadcast_to(noise.encoder_std_m ** 2 * np.eye(6), (n, 6, 6)), direct)
    return np.einsum("nij,njk->nik", Linv, J[:, :, free]) * scales.vector()[free], free


def design_jacobians(params: KinematicParameters, platform_poses: np.ndarray, noise: ReferenceNoise, *,
                     positions_only: bool, scales: ParameterScales | None = None) -> np.ndarray:
    """Whitened, scaled, gauge-reduced FK Jacobians ``(N, k, n)`` of candidate platform poses ``(N, 7)``.

    What a reference measurement at each pose would contribute, at ``params``;
    the input of :func:`choose_poses`.
    """
    J, free = _scaled_design(params, platform_poses, noise, positions_only, scales)
    return J @ gauge_basis(params, free)


def choose_poses(params: KinematicParameters, candidates: np.ndarray, n_poses: int, noise: ReferenceNoise,
                 *, positions_only: bool, scales: ParameterScales | None = None,
                 exchange_passes: int = 3) -> PoseSelection:
    """The ``n_poses`` most informative of the candidate platform poses ``(c, 7)`` (max O1)."""
    J = design_jacobians(params, candidates, noise, positions_only=positions_only, scales=scales)
    return select_poses(J, n_poses, exchange_passes=exchange_passes)


def pose_set_identifiability(params: KinematicParameters, platform_poses: np.ndarray,
                             noise: ReferenceNoise, *, positions_only: bool,
                             scales: ParameterScales | None = None) -> Identifiability:
    """Identifiability report of a planned set of platform poses ``(N, 7)``, before any measurement."""
    J, free = _scaled_design(params, platform_poses, noise, positions_only, scales)
    names = tuple(np.array(PARAMETER_NAMES)[free])
    return identifiability(J.reshape(-1, J.shape[-1]), gauge_basis(params, free), names)


__all__ = [
    "RESIDUALS",
    "CalibrationResult",
    "ReferenceNoise",
    "calibrate",
    "check_pose_count",
    "choose_poses",
    "design_jacobians",
    "free_mask",
    "pose_set_identifiability",
]
