"""A guard on the fused length's departure from the encoder that holds whatever the model.

The consistency monitor judges the data against the strut's model, so a
model wrong in the way that makes large slow deflections plausible (a mode
far too low) passes its own test. The guard asks the physics instead. The
strut end hangs on the nut by a spring whose mode is at least the strut's
physically stated floor ``ω_min`` (the model file's ``mode_range_hz``); its
acceleration is ``a = -ω² δ - 2ζω δ'``, so at the instant a deflection peaks
``|δ| = |a| / ω²``, and over the last oscillation period

    |δ(t)| ≤ (1 + 2ζ) · max |a| over the last window / ω_min².

Between the encoder (motor side) and the strut end there is also the nut:
the screw's play and its lead error, which the model file states
(``play_m``, ``nut_std_m``). So the truth lies within

    B(t) = (1 + 2ζ) · env(t) / ω_min² + play + n_σ · √(nut_std² + noise²)

of the encoder, and the guard clips the fused length's departure to
``[-B, B]``. Clipping onto an interval that holds the truth never moves the
estimate away from it (a projection onto a convex set is non-expansive): a
wrong model can make the fused length worse than the encoder by at most the
physics allows, never by its own invention. Rows where the clip acts are
flagged; the guard lets go as soon as the departure is explained again.

:func:`guard_departure` (batch) and :class:`StreamingGuard` (one sample at a
time) compute the same thing to the bit: the envelope is a causal sliding
maximum over the same window.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np
from scipy.ndimage import maximum_filter1d

from estimation.errors import ConfigError

__all__ = ["GuardResult", "GuardSpec", "StreamingGuard", "allowance", "guard_departure"]


@dataclass(frozen=True)
class GuardSpec:
    """What the physics of one strut allows between its encoder and its end (SI units).

    Attributes
    ----------
    floor_hz
        The lowest the strut's mode can physically be [Hz] (its mode range's floor).
    play_m
        The screw's play (backlash) [m], as the model file states it (0: unknown,
        then ``nut_std_m`` must cover it).
    nut_std_m
        Std of the nut's offset from the motor side (lead error, play) [m].
    noise_std_m
        Std of the encoder's and the estimate's own noise [m].
    n_sigma
        Width of the allowance in stds of the random parts.
    damping
        Largest damping ratio the bound allows for (the ``1 + 2ζ``) [-].
    window_periods
        Length of the envelope's window in periods of ``floor_hz``.
    """

    floor_hz: float
    nut_std_m: float
    play_m: float = 0.0
    noise_std_m: float = 0.0
    n_sigma: float = 4.0
    damping: float = 0.2
    window_periods: float = 1.0

    def __post_init__(self) -> None:
        for name in ("floor_hz", "n_sigma", "window_periods"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ConfigError(f"GuardSpec.{name}: {value!r}; expected a finite number > 0")
        for name in ("nut_std_m", "play_m", "noise_std_m", "damping"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise ConfigError(f"GuardSpec.{name}: {value!r}; expected a finite number >= 0")

    def window(self, dt: float) -> int:
        """Samples in the envelope's window at sample period ``dt`` [s]."""
        return max(1, round(self.window_periods / (self.floor_hz * dt)))

    @property
    def random_m(self) -> float:
        """The allowance for the random parts, ``n_σ · √(nut_std² + noise²)`` [m]."""
        return self.n_sigma * math.hypot(self.nut_std_m, self.noise_std_m)

    @property
    def scale(self) -> float:
        """``(1 + 2ζ) / (2π floor)²`` [s²]: the deflection allowed per m/s² of envelope."""
        w = 2.0 * math.pi * self.floor_hz
        return (1.0 + 2.0 * self.damping) / (w * w)

    def bound(self, envelope: np.ndarray) -> np.ndarray:
        """``B`` [m] for the acceleration envelope ``envelope`` [m/s²] (any shape)."""
        return allowance(envelope, self.scale, self.play_m + self.random_m)


def allowance(envelope: np.ndarray, scale: np.ndarray | float, offset: np.ndarray | float
              ) -> np.ndarray:
    """``B = scale · envelope + offset`` [m] (:attr:`GuardSpec.scale`; ``offset`` = play +
    random part), broadcast: the one formula of the guard, for one strut or six."""
    return envelope * scale + offset


@dataclass(frozen=True)
class GuardResult:
    """What :func:`guard_departure` decided, per sample ``(N,)``.

    Attributes
    ----------
    departure
        The departure from the encoder after the guard [m].
    bound
        The physical allowance ``B`` [m].
    active
        True where the guard clipped the departure.
    history
        The last ``|a|`` values the next piece's envelope needs (``window - 1`` at most).
    """

    departure: np.ndarray
    bound: np.ndarray
    active: np.ndarray
    history: np.ndarray


def guard_departure(departure_m: np.ndarray, accel_m_s2: np.ndarray, dt: float,
                    spec: GuardSpec, history: np.ndarray | None = None) -> GuardResult:
    """Clip the fused-minus-encoder departure ``(N,)`` [m] to what the physics allows.

    ``accel_m_s2`` ``(N,)``: the strut end's acceleration along the strut
    [m/s²] (bias and gravity removed; NaN where unknown counts as 0 in the
    envelope). ``history``: the ``|a|`` of the samples before these (the
    previous call's :attr:`GuardResult.history`), so a recording guarded in
    pieces decides as one. Pure; equal to :class:`StreamingGuard`.
    """
    d = np.asarray(departure_m, dtype=float)
    a = np.abs(np.asarray(accel_m_s2, dtype=float))
    a = np.where(np.isfinite(a), a, 0.0)
    w = spec.window(dt)
    past = np.zeros(0) if history is None else np.asarray(history, dtype=float)[-(w - 1):] \
        if w > 1 else np.zeros(0)
    full = np.concatenate([past, a])
    # Causal sliding maximum over the last w samples (this one included).
    env = maximum_filter1d(full, size=w, origin=(w - 1) // 2, mode="constant", cval=0.0)[past.size:]
    bound = spec.bound(env)
    active = (np.abs(d) > bound) & np.isfinite(d)
    clipped = np.where(active, np.copysign(bound, d), d)
    return GuardResult(clipped, bound, active, full[max(full.size - (w - 1), 0):] if w > 1
                       else np.zeros(0))


class StreamingGuard:
    """:func:`guard_departure` one sample at a time (same decisions, same values)."""

    def __init__(self, spec: GuardSpec, dt: float) -> None:
        self.spec = spec
        self._window: deque[float] = deque(maxlen=spec.window(dt))

    def reset(self) -> None:
        """Forget the envelope (a new stream)."""
        self._window.clear()

    def step(self, departure_m: float, accel_m_s2: float) -> tuple[float, float, bool]:
        """``(departure after the guard [m], bound [m], active)`` for one sample."""
        a = abs(float(accel_m_s2))
        self._window.append(a if math.isfinite(a) else 0.0)
        bound = float(self.spec.bound(np.float64(max(self._window))))
        d = float(departure_m)
        if not math.isfinite(d) or abs(d) <= bound:
            return d, bound, False
        return math.copysign(bound, d), bound, True
