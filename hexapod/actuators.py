"""Actuator readings as users have them, turned into anchor-to-anchor strut lengths [m].

Controllers report each strut as an absolute joint-to-joint length, as a length change
from a neutral pose (Rubin Observatory's hexapods), a joint value from a home position
(LinuxCNC), or raw encoder counts. All are one affine law per strut::

    L_i = reference_i + scale_i · (reading_i - zero_i)

``L`` the anchor-to-anchor length [m], ``scale`` metres per reading unit (negative when
the encoder counts down as the strut extends), ``reference`` the length at the reading
``zero``. :class:`ActuatorConvention` holds the law, is declared once in the machine file
(``to_dict`` / ``from_dict``, plain TOML types) and converts with pure functions.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from hexapod.errors import ConfigError, DataError
from hexapod.units import length_factor

KINDS = ("absolute", "relative", "counts")


def _per_strut(value: Any, name: str) -> np.ndarray:
    arr = np.array(np.broadcast_to(np.asarray(value, dtype=float), (6,)))
    if not np.all(np.isfinite(arr)):
        raise ConfigError(f"{name}: {arr.tolist()}; expected six finite numbers")
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class ActuatorConvention:
    """How a machine reports its six struts (see the module docstring).

    Attributes
    ----------
    kind : str
        ``"absolute"`` (lengths), ``"relative"`` (changes from ``reference``) or ``"counts"``.
    units : str
        Length unit of the readings (``"m"``, ``"mm"``, ``"um"``, ``"inch"``); for counts,
        the unit of ``scale`` per count.
    scale : ndarray, shape (6,)
        Reading unit per reading in ``units`` (1 for lengths; length per count for counts).
    reference : ndarray, shape (6,)
        Anchor-to-anchor length at the zero reading [m].
    zero : ndarray, shape (6,)
        Reading at which the length equals ``reference`` (0 except for counts).
    """

    kind: str
    units: str = "m"
    scale: np.ndarray | float = 1.0
    reference: np.ndarray | float = 0.0
    zero: np.ndarray | float = 0.0

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ConfigError(f"actuators.kind: {self.kind!r}; expected one of {KINDS}")
        length_factor(self.units)
        for name in ("scale", "reference", "zero"):
            object.__setattr__(self, name, _per_strut(getattr(self, name), f"actuators.{name}"))
        if np.any(self.scale == 0):
            raise ConfigError(f"actuators.scale: {self.scale.tolist()}; expected non-zero values")
        if self.kind == "absolute" and (np.any(self.reference != 0) or np.any(self.zero != 0)
                                        or np.any(self.scale != 1)):
            raise ConfigError("actuators: kind 'absolute' takes no scale, reference or zero")
        if self.kind == "relative" and (np.any(self.zero != 0) or np.any(self.scale != 1)):
            raise ConfigError("actuators: kind 'relative' takes a reference (neutral lengths) only")

    # ------------------------------------------------------------------ constructors
    @classmethod
    def absolute(cls, *, units: str = "m") -> ActuatorConvention:
        """Readings are anchor-to-anchor lengths in ``units``."""
        return cls("absolute", units)

    @classmethod
    def relative(cls, neutral_lengths_m: np.ndarray, *, units: str = "m") -> ActuatorConvention:
        """Readings in ``units`` are length changes from ``neutral_lengths_m`` (6,) [m]."""
        return cls("relative", units, reference=neutral_lengths_m)

    @classmethod
    def counts(
        cls, per_count: np.ndarray | float, zero_counts: np.ndarray | float,
        length_at_zero_m: np.ndarray, *, units: str = "m",
    ) -> ActuatorConvention:
        """Encoder counts: ``per_count`` (6,) length per count in ``units`` (signed), the
        count ``zero_counts`` (6,) read at the length ``length_at_zero_m`` (6,) [m]."""
        return cls("counts", units, scale=per_count, reference=length_at_zero_m, zero=zero_counts)

    # ------------------------------------------------------------------ conversions
    @property
    def metres_per_reading(self) -> np.ndarray:
        """Length change per unit reading, (6,) [m]."""
        return length_factor(self.units) * self.scale

    def to_lengths(self, readings: np.ndarray) -> np.ndarray:
        """Anchor-to-anchor lengths ``(..., 6)`` [m] of readings ``(..., 6)``."""
        r = np.asarray(readings, dtype=float)
        if r.shape[-1:] != (6,):
            raise DataError(f"readings: shape {r.shape}; expected (..., 6) in {self.units}")
        return self.reference + self.metres_per_reading * (r - self.zero)

    def from_lengths(self, lengths: np.ndarray) -> np.ndarray:
        """Readings ``(..., 6)`` of anchor-to-anchor lengths ``(..., 6)`` [m] (inverse of ``to_lengths``)."""
        L = np.asarray(lengths, dtype=float)
        if L.shape[-1:] != (6,):
            raise DataError(f"lengths: shape {L.shape}; expected (..., 6) in m")
        return (L - self.reference) / self.metres_per_reading + self.zero

    def to_length_variance(self, reading_variance: np.ndarray) -> np.ndarray:
        """Length variances ``(..., 6)`` [m²] of reading variances ``(..., 6)`` [reading²]."""
        return np.asarray(reading_variance, dtype=float) * self.metres_per_reading**2

    # ------------------------------------------------------------------ TOML round trip
    def to_dict(self) -> dict[str, Any]:
        """Plain-data form for an ``[actuators]`` table (``reference`` in m)."""
        table: dict[str, Any] = {"kind": self.kind, "units": self.units}
        if self.kind != "absolute":
            table["reference_m"] = self.reference.tolist()
        if self.kind == "counts":
            table["scale"] = self.scale.tolist()
            table["zero"] = self.zero.tolist()
        return table

    @classmethod
    def from_dict(cls, table: Mapping[str, Any]) -> ActuatorConvention:
        """Inverse of :meth:`to_dict`; scalars stand for six equal values."""
        allowed = {"kind", "units", "reference_m", "scale", "zero"}
        unknown = set(table) - allowed
        if unknown:
            raise ConfigError(f"actuators: unknown keys {sorted(unknown)}; expected {sorted(allowed)}")
        if "kind" not in table:
            raise ConfigError(f"actuators: missing key 'kind'; expected one of {KINDS}")
        return cls(
            str(table["kind"]), str(table.get("units", "m")), table.get("scale", 1.0),
            table.get("reference_m", 0.0), table.get("zero", 0.0),
        )
