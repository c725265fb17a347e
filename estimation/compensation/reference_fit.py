"""Learn a strut's encoder compensation from a commissioning run with a reference.

The reference is the strut-end length (a laser interferometer along the
strut, or reference TCP poses turned into lengths by inverse kinematics). The
error ``reference - encoder`` is fitted by linear least squares on::

    [-d/2 (backlash direction), table hat functions (cumulative lead error + offset),
     sin/cos(2 pi k x / lead) (periodic lead error), nuisance columns]

``d`` is the play operator's direction (:mod:`estimation.compensation.model`),
which depends on the width being fitted: the fit iterates a few times from a
plain direction sign. Nuisance columns are what the reference also contains
but the compensation must not learn (the structural deflection, about
``-a/ω²``; thermal growth, about linear in temperature): fitted, reported,
not kept.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from estimation.compensation.design import (
    count_reversals,
    direction,
    encoder_step,
    least_squares,
)
from estimation.compensation.model import EncoderCompensation, periodic_basis
from estimation.errors import DataError
from estimation.sensors.validation import as_finite

__all__ = ["CompensationFit", "amplitude_phase", "fit_with_reference", "hat_basis"]


@dataclass(frozen=True, eq=False)
class CompensationFit:
    """A learned compensation and what the fit saw.

    Attributes
    ----------
    compensation
        The :class:`EncoderCompensation`.
    residual_m
        ``(N,)`` reference - encoder not explained [m] (NaN where not fitted).
    nuisance_coefficients, nuisance_stds
        ``(m,)`` coefficients of the nuisance columns and their stds.
    reversals
        Completed reversals seen in the data.
    notes
        What could not be identified and why (empty when all was).
    """

    compensation: EncoderCompensation
    residual_m: NDArray[np.float64]
    nuisance_coefficients: NDArray[np.float64]
    nuisance_stds: NDArray[np.float64]
    reversals: int
    notes: tuple[str, ...]


def hat_basis(x: NDArray[np.float64], knots: NDArray[np.float64]) -> NDArray[np.float64]:
    """``(N, K)`` linear-interpolation weights of ``x`` on ``knots`` (held beyond the ends)."""
    eye = np.eye(knots.size)
    return np.stack([np.interp(x, knots, eye[j]) for j in range(knots.size)], axis=-1)


def amplitude_phase(coefficients: NDArray[np.float64], covariance: NDArray[np.float64]
                    ) -> tuple[float, float, float, float]:
    """``(A, A_std, phi, phi_std)`` of ``s sin θ + c cos θ = A sin(θ + phi)``, (s, c) ~ N(coef, cov)."""
    s, c = coefficients
    amp = math.hypot(s, c)
    phase = math.atan2(c, s)
    if amp == 0:
        return 0.0, float(np.sqrt(np.trace(covariance) / 2)), 0.0, math.pi
    J = np.array([[s / amp, c / amp], [-c / amp**2, s / amp**2]])
    cov = J @ covariance @ J.T
    return amp, float(np.sqrt(cov[0, 0])), phase, float(min(np.sqrt(cov[1, 1]), math.pi))


def _default_points(travel: float, lead: float) -> int:
    # Knots at least two leads apart, so the table cannot take up the periodic error.
    return int(np.clip(math.floor(travel / (2.0 * lead)) + 1, 2, 8))


def fit_with_reference(
    encoder_m: ArrayLike,
    reference_m: ArrayLike,
    *,
    screw_lead_m: float,
    harmonics: int = 2,
    table_points: int | None = None,
    nuisance: ArrayLike | None = None,
    iterations: int = 4,
    source: str = "",
) -> CompensationFit:
    """Fit backlash, lead-error table and periodic error to ``reference - encoder``.

    Parameters
    ----------
    encoder_m, reference_m
        ``(N,)`` encoder readings and reference strut lengths [m], same samples.
    screw_lead_m
        Screw lead [m] (``EncoderSpec.screw_lead_m``).
    harmonics
        Periodic harmonics ``K`` (dropped when the travel is under one lead).
    table_points
        Points of the cumulative table over the travel seen; default: as many
        as keep them two leads apart (2..8).
    nuisance
        ``(N, m)`` columns fitted alongside and not kept (deflection, thermal).
    iterations
        Refits of the play width (the direction column depends on it).
    source
        The recording, stored in the compensation.

    Raises
    ------
    DataError
        Shapes differ, a NaN or inf in the inputs (naming the array and
        sample), fewer than 10 samples.
    """
    x = as_finite("encoder_m", encoder_m, unit="m")
    ref = np.asarray(reference_m, dtype=float)
    if x.ndim != 1 or ref.shape != x.shape:
        raise DataError(f"reference_m: shape {ref.shape}; expected {x.shape} like encoder_m (N,)")
    ref = as_finite("reference_m", ref, unit="m")
    if x.size < 10:
        raise DataError(f"encoder_m: {x.size} samples; expected at least 10")
    extra = np.zeros((x.size, 0))
    if nuisance is not None:
        extra = as_finite("nuisance", nuisance)
        extra = extra.reshape(x.size, -1) if extra.ndim == 1 else extra
        if extra.shape[0] != x.size:
            raise DataError(f"nuisance: shape {extra.shape}; expected ({x.size}, m)")
    notes: list[str] = []
    hysteresis = 4.0 * encoder_step(x)
    d, known = direction(x, hysteresis)
    reversals = count_reversals(d, known)
    use_backlash = reversals >= 1
    if not use_backlash:
        notes.append("backlash not identified: no reversal of the encoder in the data")
        known = np.ones_like(known)
    xs, y = x[known], (ref - x)[known]
    travel = float(np.ptp(xs))
    if travel < screw_lead_m and harmonics > 0:
        notes.append(f"periodic lead error not identified: travel {travel * 1e3:.3g} mm under one "
                     f"lead ({screw_lead_m * 1e3:.3g} mm)")
        harmonics = 0
    points = _default_points(travel, screw_lead_m) if table_points is None else int(table_points)
    if travel <= 0:
        points = 1
    knots = np.linspace(xs.min(), xs.max(), points) if points > 1 else np.array([xs.mean()])
    fixed = [hat_basis(xs, knots), periodic_basis(xs, screw_lead_m, harmonics), extra[known]]
    width = hysteresis
    for _ in range(iterations if use_backlash else 1):
        columns = ([-0.5 * d[known][:, None]] if use_backlash else []) + fixed
        fit = least_squares(np.concatenate(columns, axis=1), y)
        if not use_backlash:
            break
        new_width = max(float(fit.coefficients[0]), 0.0)
        if abs(new_width - width) < 1e-9:
            break
        width = max(new_width, hysteresis)
        d, _ = direction(x, width)
    theta, cov, j = fit.coefficients, fit.covariance, 0
    backlash = backlash_std = 0.0
    if use_backlash:
        backlash, backlash_std, j = max(float(theta[0]), 0.0), float(np.sqrt(cov[0, 0])), 1
    table = slice(j, j + points)
    periodic = [amplitude_phase(theta[[j + points + k, j + points + harmonics + k]],
                                cov[np.ix_([j + points + k, j + points + harmonics + k],
                                           [j + points + k, j + points + harmonics + k])])
                for k in range(harmonics)]
    rest = slice(j + points + 2 * harmonics, None)
    residual = np.full(x.shape, np.nan)
    residual[known] = fit.residual
    comp = EncoderCompensation(
        backlash_m=backlash, backlash_std_m=backlash_std, backlash_identified=use_backlash,
        table_positions_m=tuple(knots), table_errors_m=tuple(theta[table]),
        table_stds_m=tuple(np.sqrt(np.diag(cov)[table])), screw_lead_m=screw_lead_m,
        lead_amplitudes_m=tuple(p[0] for p in periodic),
        lead_amplitude_stds_m=tuple(p[1] for p in periodic),
        lead_phases_rad=tuple(p[2] for p in periodic),
        lead_phase_stds_rad=tuple(p[3] for p in periodic),
        residual_rms_m=float(np.sqrt(np.mean(fit.residual**2))), method="reference",
        source=source)
    return CompensationFit(comp, residual, theta[rest], np.sqrt(np.diag(cov)[rest]),
                           reversals, tuple(notes))
