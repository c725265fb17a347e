"""Floor vibration: the ground a machine stands on, shaking it (environmental vibration).

The floor's acceleration ``a_f`` moves the whole machine. The servo, the
encoder and the reference (a laser or tracker standing on the same floor) all
measure relative to it; the accelerometer at the strut end reads the absolute
acceleration, so it sees ``a_f`` on top of the strut's own motion. In the
machine's frame the strut-end mass feels the inertial force ``-m a_f``, so
the structural mode is excited as well: its relative deflection ``y`` obeys
``ÿ + c ẏ + ω² y = -a_f·u`` (the part along the strut axis ``u``), a real
motion of the strut end that the encoder does not see.

The floor's acceleration is band-limited white noise around one frequency
(a building's floor mode, a neighbouring machine), the way floor-vibration
surveys report it: an rms level in a band.
"""

from __future__ import annotations

import warnings

import numpy as np
from scipy import signal

__all__ = ["RELATIVE_BAND", "floor_acceleration", "mode_response_to_floor"]

#: Width of the floor vibration's band, relative to its centre frequency [-]
#: (edges at ``f / (1 + B/2)`` and ``f · (1 + B/2)``).
RELATIVE_BAND = 0.4


def floor_acceleration(n: int, dt: float, rms_m_s2: float, centre_hz: float,
                       rng: np.random.Generator, *, axes: int = 1) -> np.ndarray:
    """Floor acceleration ``(n, axes)`` [m/s²] every ``dt`` [s]: ``rms_m_s2`` per axis around ``centre_hz``.

    White noise through a second-order band-pass (edges per
    :data:`RELATIVE_BAND`), run in for a second so the filter's start-up
    transient is not part of the record, then scaled to the exact rms.
    """
    lo, hi = centre_hz / (1 + RELATIVE_BAND / 2), centre_hz * (1 + RELATIVE_BAND / 2)
    sos = signal.butter(2, [lo, hi], btype="bandpass", fs=1.0 / dt, output="sos")
    lead = round(1.0 / dt)
    out = signal.sosfilt(sos, rng.standard_normal((n + lead, axes)), axis=0)[lead:]
    rms = np.sqrt(np.mean(out**2, axis=0))
    return out * (rms_m_s2 / np.where(rms > 0, rms, 1.0))


def mode_response_to_floor(floor: np.ndarray, w: np.ndarray, c: np.ndarray, dt: float
                           ) -> tuple[np.ndarray, np.ndarray]:
    """Deflection [m] and its rate [m/s] of modes ``ÿ + c ẏ + w² y = -floor``, from rest.

    ``floor`` ``(M, S)`` [m/s²] is the axial floor acceleration of ``S``
    struts, ``w`` and ``c`` ``(S,)`` their modes' ``ω`` [rad/s] and ``2ζω``
    [1/s]; the forcing is held over each step (exact for a sampled input held
    constant, and the physics rate is far above any mode).
    """
    y, v = np.empty_like(floor), np.empty_like(floor)
    for j in range(floor.shape[1]):
        den = [1.0, float(c[j]), float(w[j]) ** 2]
        for out, num in ((y, [0.0, 0.0, -1.0]), (v, [0.0, -1.0, 0.0])):
            with warnings.catch_warnings():
                # A held input reaches the output one step later: the discrete numerator's
                # leading coefficient is zero, which scipy reports as badly conditioned.
                warnings.simplefilter("ignore", signal.BadCoefficients)
                b, a, _ = signal.cont2discrete((num, den), dt, method="zoh")
            out[:, j] = signal.lfilter(np.ravel(b), a, floor[:, j])
    return y, v
