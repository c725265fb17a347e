"""Accuracy of estimated TCP poses against a reference: errors, NEES, the table.

Errors are taken on the local tangent of the estimate, as the covariance is:
``ξ = log6(T_est⁻¹ · T_ref)`` (so ``T_ref = T_est · exp6(ξ)``). The position
error reported in µm is the distance between the two TCP points, the
orientation error in µrad the angle of ``R_estᵀ R_ref``. The NEES
``ξᵀ Σ⁻¹ ξ`` of a consistent 6-D estimate is χ²₆: mean 6, and the mean over
``M`` independent samples lies inside ``χ²_{6M}(0.025, 0.975) / M`` with 95 %
probability. Consecutive samples of a trajectory are correlated, so the
interval applies to averages over independent runs (seeds), not over the
samples of one run.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from scipy import stats

from estimation.errors import DataError
from kinematics import xyzquat_to_rt


def pose_errors(estimates: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """Local errors ``ξ = log6(T_est⁻¹ T_ref)`` ``(N, 6)`` [m, rad] of ``(N, 7)`` poses.

    Rows where either pose is NaN give NaN errors.
    """
    est, ref = np.asarray(estimates, dtype=float), np.asarray(reference, dtype=float)
    if est.shape != ref.shape or est.ndim != 2 or est.shape[1] != 7:
        raise DataError(f"poses: shapes {est.shape} and {ref.shape}; expected equal (N, 7)")
    out = np.full((est.shape[0], 6), np.nan)
    good = np.isfinite(est).all(axis=1) & np.isfinite(ref).all(axis=1)
    R_e, p_e = xyzquat_to_rt(est[good])
    R_r, p_r = xyzquat_to_rt(ref[good])
    rows = np.flatnonzero(good)
    for k, row in enumerate(rows):
        delta = pin.SE3(R_e[k], p_e[k]).actInv(pin.SE3(R_r[k], p_r[k]))
        out[row] = pin.log6(delta).vector
    return out


def nees(errors: np.ndarray, covariances: np.ndarray) -> np.ndarray:
    """``ξᵀ Σ⁻¹ ξ`` ``(N,)`` for errors ``(N, n)`` and covariances ``(N, n, n)``."""
    xi = np.asarray(errors, dtype=float)
    good = np.isfinite(xi).all(axis=1) & np.isfinite(covariances).all(axis=(1, 2))
    out = np.full(xi.shape[0], np.nan)
    if good.any():
        sol = np.linalg.solve(covariances[good], xi[good][..., None])[..., 0]
        out[good] = np.einsum("ij,ij->i", xi[good], sol)
    return out


def nees_interval(dof: int, count: int, probability: float = 0.95) -> tuple[float, float]:
    """Two-sided interval of the mean of ``count`` independent χ²_dof NEES values."""
    alpha = 1.0 - probability
    lo, hi = stats.chi2.ppf([alpha / 2, 1 - alpha / 2], df=dof * count)
    return float(lo / count), float(hi / count)


@dataclass(frozen=True)
class Accuracy:
    """Accuracy of one estimate series.

    Attributes
    ----------
    position_rms_um, position_max_um
        TCP position error [µm].
    orientation_rms_urad, orientation_max_urad
        TCP orientation error [µrad].
    nees_mean
        Mean NEES over the samples with a covariance (NaN without one).
    samples
        Samples counted (rows with both poses).
    """

    position_rms_um: float
    position_max_um: float
    orientation_rms_urad: float
    orientation_max_urad: float
    nees_mean: float
    samples: int


def accuracy(
    estimates: np.ndarray,
    reference: np.ndarray,
    covariances: np.ndarray | None = None,
    *,
    skip: int = 0,
) -> Accuracy:
    """Accuracy of ``(N, 7)`` TCP poses against ``(N, 7)`` reference poses.

    ``skip`` leading samples (the filters' warm-up) are left out.
    """
    est, ref = np.asarray(estimates)[skip:], np.asarray(reference)[skip:]
    xi = pose_errors(est, ref)
    good = np.isfinite(xi).all(axis=1)
    if not good.any():
        raise DataError("accuracy: no sample with both an estimate and a reference")
    _, p_e = xyzquat_to_rt(est[good])
    _, p_r = xyzquat_to_rt(ref[good])
    position = np.linalg.norm(p_e - p_r, axis=1) * 1e6
    angle = np.linalg.norm(xi[good, 3:], axis=1) * 1e6
    mean_nees = float("nan")
    if covariances is not None:
        values = nees(xi, np.asarray(covariances)[skip:])
        if np.isfinite(values).any():
            mean_nees = float(np.nanmean(values))
    return Accuracy(
        position_rms_um=float(np.sqrt(np.mean(position**2))),
        position_max_um=float(position.max()),
        orientation_rms_urad=float(np.sqrt(np.mean(angle**2))),
        orientation_max_urad=float(angle.max()),
        nees_mean=mean_nees,
        samples=int(good.sum()),
    )


def format_table(rows: dict[str, Accuracy], *, runs: int = 1) -> str:
    """The accuracy table: one line per estimate, and the NEES against χ²₆ bounds.

    ``runs`` is the number of independent runs averaged in the NEES column;
    the bound printed is the 95 % interval of a mean over that many runs
    (for one run it is only indicative: the samples are correlated).
    """
    lo, hi = nees_interval(6, runs)
    header = (f"{'estimate':<34} {'pos RMS µm':>11} {'pos max µm':>11} "
              f"{'rot RMS µrad':>13} {'rot max µrad':>13} {'NEES':>7}")
    lines = [header, "-" * len(header)]
    for name, acc in rows.items():
        nees_text = "" if not np.isfinite(acc.nees_mean) else f"{acc.nees_mean:7.2f}"
        lines.append(f"{name:<34} {acc.position_rms_um:11.2f} {acc.position_max_um:11.2f} "
                     f"{acc.orientation_rms_urad:13.2f} {acc.orientation_max_urad:13.2f} "
                     f"{nees_text:>7}")
    lines.append(f"TCP NEES: consistent mean 6 (χ²₆); 95 % interval of a mean over {runs} "
                 f"run(s): [{lo:.2f}, {hi:.2f}]")
    verdicts = [f"{name}: {_nees_verdict(acc.nees_mean, lo, hi)}" for name, acc in rows.items()
                if np.isfinite(acc.nees_mean)]
    if verdicts:
        lines.append("; ".join(verdicts))
    return "\n".join(lines)


def _nees_verdict(value: float, lo: float, hi: float) -> str:
    """Whether a mean NEES is inside its interval, and what it says when it is not."""
    if value > hi:
        return f"{value:.3g} above it: the stated covariance is too small (over-confident)"
    if value < lo:
        return f"{value:.3g} below it: the stated covariance is too large (cautious)"
    return f"{value:.3g} inside it"


__all__ = ["Accuracy", "accuracy", "format_table", "nees", "nees_interval", "pose_errors"]
