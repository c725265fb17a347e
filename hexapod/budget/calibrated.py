"""The geometry error left after a calibration, as one budget source with its full covariance.

A calibration leaves the anchors, length offsets and TCP offset with a
correlated covariance (48 x 48 on the geometry-error vector ``g`` of
:mod:`kinematics.sensitivity`); the isotropic, independent
``base_anchors`` / ``platform_anchors`` / ``tcp_offset`` sources cannot carry
those correlations, which is where most of the benefit lies (errors that the
pose set could not see are also errors the workspace barely feels).
:func:`calibrated_sources` swaps them for one :class:`CalibratedGeometry`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import ClassVar

import numpy as np

from estimation.errors import ConfigError
from hexapod.budget.sources import ErrorSource
from kinematics.sensitivity import N_PARAMETERS

#: Sources a calibration replaces.
REPLACED = ("base_anchors", "platform_anchors", "tcp_offset")


@dataclass(frozen=True)
class CalibratedGeometry(ErrorSource):
    """Residual geometry error of a calibration: ``g = S z``, ``S`` a factor ``(48, k)`` of its covariance."""

    factor_rows: tuple[tuple[float, ...], ...] = ()
    behaviour: ClassVar[str] = "systematic"
    kind: ClassVar[str] = "calibrated_geometry"
    correlation: ClassVar[str] = "full covariance of the identified parameters"

    def __post_init__(self) -> None:
        S = np.asarray(self.factor_rows, dtype=float)
        if S.ndim != 2 or S.shape[0] != N_PARAMETERS or not np.all(np.isfinite(S)):
            raise ConfigError(f"calibrated_geometry.factor_rows: shape {S.shape}; expected finite "
                              f"({N_PARAMETERS}, k)")

    @classmethod
    def from_covariance(cls, covariance: np.ndarray) -> CalibratedGeometry:
        """From a covariance ``(48, 48)`` [m^2, rad^2] (symmetric positive semi-definite)."""
        C = np.asarray(covariance, dtype=float)
        w, V = np.linalg.eigh(0.5 * (C + C.T))
        keep = w > 1e-12 * max(float(w.max()), np.finfo(float).tiny)
        S = V[:, keep] * np.sqrt(w[keep])
        return cls(factor_rows=tuple(map(tuple, S)))

    def factor(self, lengths: np.ndarray, reference_lengths: np.ndarray) -> np.ndarray:
        S = np.asarray(self.factor_rows, dtype=float)
        return np.broadcast_to(S, (*lengths.shape[:-1], *S.shape)).copy()


def calibrated_sources(sources: Sequence[ErrorSource], covariance: np.ndarray, *,
                       orientation_identified: bool = True) -> tuple[ErrorSource, ...]:
    """``sources`` with the anchor and TCP-offset sources replaced by the calibration's covariance.

    Without a reference orientation the TCP rotation is not identified: the
    prior ``tcp_offset`` rotation std is kept (its translation part set to 0).
    """
    out: list[ErrorSource] = []
    for s in sources:
        if s.kind == "tcp_offset" and not orientation_identified:
            out.append(replace(s, translation_std_m=0.0))
        elif s.kind not in REPLACED:
            out.append(s)
    out.append(CalibratedGeometry.from_covariance(covariance))
    return tuple(out)


__all__ = ["REPLACED", "CalibratedGeometry", "calibrated_sources"]
