"""Identifiability of a geometric calibration: SVD, observability index, pose selection.

The identification Jacobian is whitened (rows divided by the noise of each
residual, :func:`kinematics.calibration_model.whitening`) and scaled (each
parameter column multiplied by its a-priori scale, :class:`ParameterScales`),
then restricted to the gauge-respecting corrections
(:func:`kinematics.calibration_model.gauge_basis`). Its singular values are then
dimensionless: ``sigma_k`` is how many times better than its prior the
combination ``v_k`` is determined (posterior std = prior / ``sigma_k``). A
combination with ``sigma_k < 1`` is *weakly determined* (worse than its
prior); one with ``sigma_k < NULL_THRESHOLD`` or numerically zero is *not
identified* by the pose set. Each is named by the parameters with the largest
components. On a hexapod the weak ones are typically a strut length offset
against its base anchor moved along the strut: the strut directions vary by
only ~10 degrees over a workspace, so the two act almost alike there.

The observability index is O1 of Borm & Menq (1991, also used by Nahvi &
Hollerbach 1996): ``O1 = (sigma_1 ... sigma_n)^(1/n) / sqrt(m)`` for ``n``
parameters and ``m`` scalar measurements. At a fixed number of poses
maximising O1 is maximising ``det(J^T J)`` (D-optimality); the pose selection
does that greedily, then improves the set by single exchanges.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from estimation.errors import DataError

#: Singular values below this fraction of the largest are structural zeros.
RANK_RTOL = 1e-9
#: Scaled singular values below this are not identified (posterior std > 1000 x prior).
NULL_THRESHOLD = 1e-3


@dataclass(frozen=True)
class ParameterScales:
    """A-priori scales of the corrections (how far the real machine may be from nominal).

    ``length_m`` (strut length offsets), ``anchor_m`` (each anchor coordinate),
    ``tcp_m`` (TCP offset translation) [m]; ``tcp_rad`` (TCP offset rotation) [rad].
    """

    length_m: float = 1e-4
    anchor_m: float = 1e-4
    tcp_m: float = 1e-4
    tcp_rad: float = 1e-4

    def __post_init__(self) -> None:
        for name in ("length_m", "anchor_m", "tcp_m", "tcp_rad"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise DataError(f"ParameterScales.{name}: {value!r}; expected a finite value > 0")

    def vector(self) -> np.ndarray:
        """Scales (48,) in the order of ``PARAMETER_NAMES``."""
        return np.concatenate([np.full(6, self.length_m), np.full(36, self.anchor_m),
                               np.full(3, self.tcp_m), np.full(3, self.tcp_rad)])


@dataclass(frozen=True)
class Combination:
    """One poorly determined parameter combination: its singular value and leading parameters.

    ``names`` and ``weights`` are the parameters with the largest components of
    the (scaled, unit) direction, largest first.
    """

    singular_value: float
    names: tuple[str, ...]
    weights: tuple[float, ...]

    def describe(self) -> str:
        """``0.71 base1_x - 0.70 platform1_x (sigma 3e-12)``-style text."""
        terms = " ".join(f"{w:+.2f} {n}" for n, w in zip(self.names, self.weights, strict=True))
        return f"{terms} (sigma {self.singular_value:.2g})"


@dataclass(frozen=True, eq=False)
class Identifiability:
    """SVD summary of a scaled identification Jacobian.

    Attributes
    ----------
    singular_values : ndarray, shape (n,)
        Of the scaled, whitened Jacobian restricted to the gauge, descending.
    observability : float
        O1 of Borm & Menq (see the module docstring).
    n_measurements, n_parameters : int
        Scalar residuals ``m`` and gauge-free parameters ``n``.
    unidentified : tuple of Combination
        Combinations with ``sigma < NULL_THRESHOLD`` (or structurally zero).
    weak : tuple of Combination
        The other combinations with ``sigma < 1`` (determined worse than their prior).
    """

    singular_values: np.ndarray
    observability: float
    n_measurements: int
    n_parameters: int
    unidentified: tuple[Combination, ...]
    weak: tuple[Combination, ...]

    @property
    def identified(self) -> bool:
        """True when no combination is left unidentified."""
        return not self.unidentified

    @property
    def condition(self) -> float:
        """Ratio of the largest to the smallest singular value (inf when rank deficient)."""
        s = self.singular_values
        return float(s[0] / s[-1]) if s[-1] > 0 else float("inf")


def observability_index(singular_values: np.ndarray, n_measurements: int) -> float:
    """O1 = geometric mean of the singular values over ``sqrt(n_measurements)`` (0 if any is 0)."""
    s = np.asarray(singular_values, dtype=float)
    if np.any(s <= 0):
        return 0.0
    return float(np.exp(np.mean(np.log(s))) / np.sqrt(n_measurements))


def identifiability(
    J_scaled: np.ndarray,
    basis: np.ndarray,
    names: tuple[str, ...],
    *,
    top: int = 4,
) -> Identifiability:
    """Identifiability report of a scaled, whitened Jacobian ``(m, n_free)`` and the gauge ``basis``.

    ``basis`` ``(n_free, n)`` spans the gauge-respecting corrections; ``names``
    ``(n_free,)`` names the free parameters. Combinations with a singular value
    below 1 are reported (``weak``; ``unidentified`` below ``NULL_THRESHOLD`` or
    ``RANK_RTOL`` times the largest), each by its ``top`` leading parameters.
    """
    J = np.asarray(J_scaled, dtype=float) @ basis
    m, n = J.shape
    _, s, Vt = np.linalg.svd(J, full_matrices=True)
    s_full = np.zeros(n)
    s_full[: s.size] = s
    weak, null = [], []
    largest = s_full[0] if n else 0.0
    for k in range(n):
        if s_full[k] < 1.0:
            direction = basis @ Vt[k]
            order = np.argsort(-np.abs(direction))[:top]
            sign = np.sign(direction[order[0]]) or 1.0
            combination = Combination(float(s_full[k]), tuple(names[j] for j in order),
                                      tuple(float(sign * direction[j]) for j in order))
            structural = s_full[k] < NULL_THRESHOLD or s_full[k] <= RANK_RTOL * largest
            (null if structural else weak).append(combination)
    return Identifiability(s_full, observability_index(s_full, m), m, n, tuple(null), tuple(weak))


@dataclass(frozen=True, eq=False)
class PoseSelection:
    """Poses picked from a candidate set: ``indices`` (n,) into it, their O1 and ``log det(J^T J)``."""

    indices: np.ndarray
    observability: float
    log_det: float


def _gains(A_inv: np.ndarray, J: np.ndarray) -> np.ndarray:
    # log det(A + J_k^T J_k) - log det(A) = log det(I + J_k A^-1 J_k^T), for every candidate k
    M = np.einsum("cij,jk,clk->cil", J, A_inv, J)
    M[:, np.arange(M.shape[1]), np.arange(M.shape[1])] += 1.0
    return np.linalg.slogdet(M)[1]


def select_poses(J_candidates: np.ndarray, n_poses: int, *, exchange_passes: int = 3,
                 ridge: float = 1e-6) -> PoseSelection:
    """Pick ``n_poses`` of the candidates maximising ``det(J^T J)`` (so O1): greedy, then exchanges.

    ``J_candidates`` ``(c, k, n)`` is each candidate's scaled, whitened and
    gauge-reduced Jacobian (``k`` residuals). ``ridge`` (in units of the scaled
    information) keeps the first, rank-deficient steps defined.
    """
    J = np.asarray(J_candidates, dtype=float)
    c, k, n = J.shape
    if not 1 <= n_poses <= c:
        raise DataError(f"n_poses: {n_poses}; expected 1..{c} (the number of candidates)")
    info = np.einsum("cki,ckj->cij", J, J)
    A = ridge * np.eye(n)
    chosen: list[int] = []
    available = np.ones(c, dtype=bool)
    for _ in range(n_poses):
        gains = np.where(available, _gains(np.linalg.inv(A), J), -np.inf)
        best = int(np.argmax(gains))
        chosen.append(best)
        available[best] = False
        A = A + info[best]
    for _ in range(exchange_passes):
        improved = False
        for slot in range(n_poses):
            out = chosen[slot]
            A_minus = A - info[out]
            gains = np.where(available, _gains(np.linalg.inv(A_minus), J), -np.inf)
            keep = _gains(np.linalg.inv(A_minus), J[out:out + 1])[0]
            best = int(np.argmax(gains))
            if gains[best] > keep + 1e-9:
                available[out], available[best] = True, False
                chosen[slot] = best
                A = A_minus + info[best]
                improved = True
        if not improved:
            break
    indices = np.array(sorted(chosen))
    s = np.linalg.svd(J[indices].reshape(-1, n), compute_uv=False)
    return PoseSelection(indices, observability_index(s, n_poses * k),
                         float(np.linalg.slogdet(A - ridge * np.eye(n))[1]))


__all__ = [
    "NULL_THRESHOLD",
    "RANK_RTOL",
    "Combination",
    "Identifiability",
    "ParameterScales",
    "PoseSelection",
    "identifiability",
    "observability_index",
    "select_poses",
]
