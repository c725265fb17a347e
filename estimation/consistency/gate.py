"""NIS gate: reject measurements whose innovation is implausible under the filter.

A measurement whose NIS exceeds the χ²(dof) quantile at ``probability`` is
rejected (the filter then skips its update). Rejections are returned as a mask
and counted, so a caller can flag them in its output; nothing is dropped
silently. :class:`NisGate`'s own default, 0.9973, is the "3σ" probability: a
consistent scalar filter rejects 0.27 % of good samples.

The fusion filters (one strut, six struts) gate each channel at
:data:`FUSION_GATE_PROBABILITY` instead: a gated encoder sample leaves the
filter coasting on its model, and the moments a 3σ gate rejects are the
sharp starts and stops of a move, where the motor-side model is least right;
the fused length then departs from the encoder by the model's error, which
is what "never worse than the encoder" forbids. Real encoder faults (a
jump, a stuck count) are the fault detectors' to find.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import stats

from estimation.errors import ConfigError
from estimation.sensors.validation import as_finite

__all__ = ["FUSION_GATE_PROBABILITY", "GateResult", "NisGate"]

#: Per-channel gate of the fusion filters: a 1e-9 tail (χ²₁ threshold 37.3), so a sample
#: is rejected only when no plausible error of the model explains it.
FUSION_GATE_PROBABILITY = 0.999999999


@dataclass(frozen=True, eq=False)
class GateResult:
    """Outcome of gating a batch: ``accepted`` mask, counts and the rejected indices."""

    accepted: NDArray[np.bool_]
    n_accepted: int
    n_rejected: int
    threshold: float

    @property
    def rejected(self) -> NDArray[np.bool_]:
        """Mask of rejected samples (the flags to write out)."""
        return ~self.accepted

    @property
    def rejected_indices(self) -> tuple[NDArray[np.intp], ...]:
        """Indices of the rejected samples, as ``np.nonzero`` gives them."""
        return np.nonzero(~self.accepted)


@dataclass(frozen=True)
class NisGate:
    """χ² gate on the NIS of a ``dof``-dimensional measurement.

    Parameters
    ----------
    dof : measurement dimension m (1 for a strut encoder).
    probability : probability that a consistent, fault-free sample passes.
    """

    dof: int
    probability: float = field(default=0.9973, kw_only=True)
    threshold: float = field(init=False)

    def __post_init__(self) -> None:
        if not isinstance(self.dof, (int, np.integer)) or self.dof < 1:
            raise ConfigError(f"NisGate.dof: {self.dof!r}; expected an integer >= 1")
        if not 0.0 < self.probability < 1.0:
            raise ConfigError(f"NisGate.probability: {self.probability!r}; expected in (0, 1)")
        object.__setattr__(self, "threshold", float(stats.chi2.ppf(self.probability, self.dof)))

    def accept(self, nis_values: ArrayLike) -> NDArray[np.bool_]:
        """Return True where ``nis_values`` (any shape) pass the gate; NaN raises DataError."""
        return as_finite("nis_values", nis_values) <= self.threshold

    def evaluate(self, nis_values: ArrayLike) -> GateResult:
        """Gate ``nis_values`` (any shape) and count the outcome."""
        accepted = self.accept(nis_values)
        n_ok = int(np.count_nonzero(accepted))
        return GateResult(accepted, n_ok, int(accepted.size - n_ok), self.threshold)
