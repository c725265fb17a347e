"""Encoder compensation of one ball-screw strut: backlash and lead error (ISO 230-2 sense).

The encoder counts the motor shaft; the nut (and so the strut) sits at the
motor-side position plus the screw's lead error, behind a play of width
``w``. The compensation maps an encoder reading ``x`` [m] to the nut position::

    compensated = play_w(x) + table(x) + sum_k A_k sin(2 pi k x / lead + phi_k)

**Backlash, sign convention.** ``play_w`` is the play (backlash) operator: the
nut follows the motor at ``w/2`` *behind* it, ``x - w/2`` while the encoder
moves towards larger readings and ``x + w/2`` while it moves towards smaller
ones; after a reversal the nut stands still until the motor has taken up the
play (``w`` of reverse travel), as it does on the machine. Its hysteresis is
the play itself: a back-and-forth of the reading smaller than ``w``
(quantisation noise, a flickering count) never moves the output. The
*direction* ``d = (x - play_w(x)) / (w/2)`` is +1 on outward motion and -1
on inward motion; the correction ``play_w(x) - x = -(w/2) d``.

**Lead error.** ``table`` is the cumulative pitch-error table of a CNC: errors
at positions along the travel (the nut minus the encoder, in the encoder's
own coordinate), linearly interpolated and held beyond its ends; it also
carries the constant offset left by homing. The periodic part repeats every
screw turn (``lead``) with harmonics ``k = 1..K`` of amplitude ``A_k`` and
phase ``phi_k`` at encoder reading 0.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from estimation.errors import ConfigError
from estimation.sensors.validation import as_finite

__all__ = ["EncoderCompensation", "periodic_basis", "periodic_correction", "play_operator"]


def play_operator(encoder_m: ArrayLike, width_m: float, *, initial_direction: int | None = None
                  ) -> NDArray[np.float64]:
    """Nut position behind a play of ``width_m`` [m], for encoder readings ``(..., N)`` [m].

    ``initial_direction`` (+1 or -1) says from which side the play is engaged
    at the first sample (+1: the last move before the record was outward, so
    the nut is ``w/2`` behind); ``None`` takes the direction of the first
    motion of more than ``width_m``, i.e. no take-up at the start.
    """
    x = as_finite("encoder_m", encoder_m, unit="m")
    if x.shape[-1] == 0:
        return x.copy()
    half = 0.5 * float(width_m)
    flat = x.reshape(-1, x.shape[-1])
    out = np.empty_like(flat)
    for row, series in enumerate(flat):
        d0 = initial_direction
        if d0 is None:
            moved = np.flatnonzero(np.abs(series - series[0]) > 2.0 * half)
            d0 = 1 if moved.size == 0 or series[moved[0]] > series[0] else -1
        nut = series[0] - d0 * half
        for k, value in enumerate(series):
            nut = min(max(nut, value - half), value + half)
            out[row, k] = nut
    return out.reshape(x.shape)


def periodic_basis(encoder_m: NDArray[np.float64], lead_m: float, harmonics: int
                   ) -> NDArray[np.float64]:
    """``(..., N, 2K)`` columns ``sin, cos`` of ``2 pi k x / lead``, ``k = 1..K``."""
    k = np.arange(1, harmonics + 1)
    angle = 2.0 * np.pi * encoder_m[..., None] * k / lead_m
    return np.concatenate([np.sin(angle), np.cos(angle)], axis=-1)


def periodic_correction(encoder_m: ArrayLike, lead_m: float, coefficients: ArrayLike
                        ) -> NDArray[np.float64]:
    """Lead error nut - encoder ``(..., N)`` [m] of the periodic coefficients ``(2K,)`` [m]
    (``sin`` then ``cos`` of harmonics ``1..K``, :func:`periodic_basis`) at readings ``(..., N)``."""
    x = np.asarray(encoder_m, dtype=float)
    c = np.asarray(coefficients, dtype=float)
    if c.size == 0:
        return np.zeros_like(x)
    return periodic_basis(x, lead_m, c.size // 2) @ c


def _floats(name: str, values: Any) -> tuple[float, ...]:
    try:
        items = tuple(float(v) for v in values)
    except (TypeError, ValueError):
        raise ConfigError(f"EncoderCompensation.{name}: {values!r}; expected a list of numbers"
                          ) from None
    if not all(math.isfinite(v) for v in items):
        raise ConfigError(f"EncoderCompensation.{name}: {values!r}; expected finite numbers")
    return items


@dataclass(frozen=True)
class EncoderCompensation:
    """What one strut's encoder needs to read the nut: backlash and lead-error table.

    Attributes
    ----------
    backlash_m, backlash_std_m
        Play ``w`` between screw and nut and its std [m] (``w >= 0``).
    backlash_identified
        False when the data could not show the play (no reversal): then
        ``backlash_m`` is 0 and no backlash is compensated.
    table_positions_m, table_errors_m, table_stds_m
        Cumulative lead-error table: encoder readings [m] (increasing), the
        error nut - encoder there [m] and its std [m]; at least one point.
    screw_lead_m
        Nut travel per screw turn [m], the period of the periodic part.
    lead_amplitudes_m, lead_amplitude_stds_m
        ``A_k`` [m] of harmonics ``k = 1..K`` and their stds.
    lead_phases_rad, lead_phase_stds_rad
        ``phi_k`` [rad] at encoder reading 0 and their stds.
    residual_rms_m
        RMS of what the fit left unexplained [m].
    method
        ``"reference"`` (laser / reference poses), ``"accelerometer"``
        (reference-free, backlash only) or ``"none"``.
    source
        The recording it was learned from.
    """

    backlash_m: float = 0.0
    backlash_std_m: float = 0.0
    backlash_identified: bool = False
    table_positions_m: tuple[float, ...] = (0.0,)
    table_errors_m: tuple[float, ...] = (0.0,)
    table_stds_m: tuple[float, ...] = (0.0,)
    screw_lead_m: float = 5e-3
    lead_amplitudes_m: tuple[float, ...] = ()
    lead_amplitude_stds_m: tuple[float, ...] = ()
    lead_phases_rad: tuple[float, ...] = ()
    lead_phase_stds_rad: tuple[float, ...] = ()
    residual_rms_m: float = 0.0
    method: str = "none"
    source: str = ""

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, (tuple, list)):
                object.__setattr__(self, f.name, _floats(f.name, value))
            elif f.name not in ("method", "source", "backlash_identified") and not (
                    isinstance(value, (int, float)) and math.isfinite(value)):
                raise ConfigError(f"EncoderCompensation.{f.name}: {value!r}; expected a finite number")
        for name in ("backlash_m", "backlash_std_m", "residual_rms_m"):
            if getattr(self, name) < 0:
                raise ConfigError(f"EncoderCompensation.{name}: {getattr(self, name)!r}; "
                                  "expected >= 0 m")
        if self.screw_lead_m <= 0:
            raise ConfigError(f"EncoderCompensation.screw_lead_m: {self.screw_lead_m!r}; "
                              "expected > 0 m")
        n = len(self.table_positions_m)
        if n < 1 or len(self.table_errors_m) != n or len(self.table_stds_m) != n:
            raise ConfigError(
                f"EncoderCompensation.table_*: {n} positions, {len(self.table_errors_m)} errors, "
                f"{len(self.table_stds_m)} stds; expected the same number >= 1")
        if n > 1 and not (np.diff(self.table_positions_m) > 0).all():
            raise ConfigError(f"EncoderCompensation.table_positions_m: {self.table_positions_m!r}; "
                              "expected strictly increasing")
        k = len(self.lead_amplitudes_m)
        if any(len(getattr(self, name)) != k for name in (
                "lead_amplitude_stds_m", "lead_phases_rad", "lead_phase_stds_rad")):
            raise ConfigError("EncoderCompensation.lead_*: amplitudes, phases and their stds "
                              f"differ in length; expected {k} of each")
        if self.method not in ("reference", "accelerometer", "none"):
            raise ConfigError(f"EncoderCompensation.method: {self.method!r}; expected "
                              "'reference', 'accelerometer' or 'none'")

    @property
    def harmonics(self) -> int:
        """Number ``K`` of periodic harmonics."""
        return len(self.lead_amplitudes_m)

    def lead_correction(self, encoder_m: ArrayLike) -> NDArray[np.float64]:
        """Lead error nut - motor side ``(..., N)`` [m] at encoder readings ``(..., N)`` [m]."""
        x = as_finite("encoder_m", encoder_m, unit="m")
        out = np.interp(x, self.table_positions_m, self.table_errors_m)
        for k, (amp, phase) in enumerate(zip(self.lead_amplitudes_m, self.lead_phases_rad,
                                             strict=True), start=1):
            out = out + amp * np.sin(2.0 * np.pi * k * x / self.screw_lead_m + phase)
        return out

    def apply(self, encoder_m: ArrayLike, *, initial_direction: int | None = None
              ) -> NDArray[np.float64]:
        """Compensated readings ``(..., N)`` [m] (the nut position) of a time series ``(..., N)`` [m].

        The last axis is time (the backlash depends on the direction of
        motion); ``initial_direction`` as in :func:`play_operator`.
        """
        x = as_finite("encoder_m", encoder_m, unit="m")
        nut = play_operator(x, self.backlash_m, initial_direction=initial_direction) \
            if self.backlash_m > 0 else x
        return nut + self.lead_correction(x)

    def to_dict(self) -> dict[str, Any]:
        """Plain TOML types: the ``[compensation.strutN]`` table."""
        out: dict[str, Any] = {}
        for f in fields(self):
            value = getattr(self, f.name)
            out[f.name] = [float(v) for v in value] if isinstance(value, tuple) else value
        return out

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], *, where: str = "compensation") -> EncoderCompensation:
        """Read a table written by :meth:`to_dict`; ``where`` names it in error messages."""
        if not isinstance(data, Mapping):
            raise ConfigError(f"{where}: {type(data).__name__}; expected a table")
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise ConfigError(f"{where}: unknown keys {unknown}; expected some of {sorted(known)}")
        values = dict(data)
        for name in ("backlash_identified",):
            if name in values and not isinstance(values[name], bool):
                raise ConfigError(f"{where}.{name}: {values[name]!r}; expected true or false")
        for name in ("method", "source"):
            if name in values and not isinstance(values[name], str):
                raise ConfigError(f"{where}.{name}: {values[name]!r}; expected a string")
        try:
            return cls(**values)
        except ConfigError as exc:
            raise ConfigError(f"{where}: {exc}") from None
