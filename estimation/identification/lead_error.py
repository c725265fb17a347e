"""The screw's periodic lead error, learned from the accelerometer: what moves with the strut's speed.

The encoder counts the motor shaft; the nut sits at the motor side plus the
screw's lead error, which repeats every turn: ``e(x) = Σ_k c_k·basis_k(x)``
with ``sin`` and ``cos`` of ``2πk x / lead`` (:func:`~estimation.compensation.
model.periodic_basis`). At strut speed ``v`` it is a vibration at ``k·v/lead``
Hz that the encoder cannot see and the accelerometer can: at 0.2 m/s on a 5 mm
screw, 40 Hz, inside the band of the structural modes. A fit that has no term
for it takes it for a mode (a light mode, low, where the lead error sweeps
through), and the fused length follows the wrong model.

Both the mode and the lead error reach the accelerometer through the strut's
transmissibility ``T`` (the nut's motion, the motor's plus the lead error,
excites the mode) and the sensor's own response ``S``::

    accel = T·S·(α·ẍ_encoder + Σ_k c_k·d²/dt² basis_k(x)) + noise

linear in ``α`` (the accelerometer's scale, ≈ 1) and ``c`` for a given mode
``(f, ζ)``, so the fit is a search over the mode with the linear part solved
at each point (variable projection), in the frequency domain over the band
where a mode shows. The lead error is accepted only when it is seen on data
it was not fitted on: the samples are split into interleaved blocks (so both
parts see the same motion); fitted on either part, it must lower the other
part's residual, and both must find the same error (the same screw).
Otherwise the strut has none, and says why.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from estimation.compensation.model import periodic_basis, periodic_correction
from estimation.identification.frequency import (
    encoder_acceleration,
    sensor_response,
    transmissibility,
)

__all__ = ["LEAD_HARMONICS", "LeadErrorFit", "fit_lead_error"]

#: Harmonics of the once-per-turn lead error fitted (ball screws: the first dominates,
#: the second follows from a nut's two load paths).
LEAD_HARMONICS = 2
#: The two parts' lead errors agree when they differ by at most this fraction of the larger.
AGREEMENT = 0.5
#: A lead error fitted on one part must remove at least this fraction of the other part's
#: residual: the margin over chance (four columns fitted on thousands of samples remove
#: about 0.1 % of anything).
MIN_GAIN = 0.01
#: The band judged, as multiples of the mode range: where a mode in the range shows.
BAND = (0.6, 1.5)
#: Length of the interleaved blocks of the held-out split [s].
BLOCK_S = 0.25
#: Mode grid of the search: points over the range, and the damping ratios tried.
N_FREQUENCIES = 32
DAMPINGS = (0.005, 0.02, 0.08)


@dataclass(frozen=True)
class LeadErrorFit:
    """The periodic lead error one strut's recording shows, or why it shows none.

    Attributes
    ----------
    accepted
        True when the error was seen on both held-out parts, consistently.
    coefficients_m
        ``(2K,)`` ``sin`` then ``cos`` coefficients of harmonics ``1..K`` [m]
        (the whole recording's fit; zeros when not accepted).
    coefficient_stds_m
        Their standard deviations [m] (half the two parts' difference).
    screw_lead_m
        The period [m].
    held_out_gain
        ``(2,)`` fraction of each part's residual that the other part's lead
        error removes (at least :data:`MIN_GAIN` to be accepted).
    mode_hz, damping
        The mode the fit found with the lead error (a candidate, not a result).
    reason
        Why it was not accepted ("" when it was).
    """

    accepted: bool
    coefficients_m: tuple[float, ...]
    coefficient_stds_m: tuple[float, ...]
    screw_lead_m: float
    held_out_gain: tuple[float, float]
    mode_hz: float
    damping: float
    reason: str = ""

    @property
    def amplitudes_m(self) -> np.ndarray:
        """``(K,)`` amplitude of each harmonic [m]."""
        c = np.asarray(self.coefficients_m)
        k = c.size // 2
        return np.hypot(c[:k], c[k:])

    def correction(self, encoder_m: np.ndarray) -> np.ndarray:
        """Nut minus encoder ``(..., N)`` [m] at the readings ``(..., N)`` [m] (0 if not accepted)."""
        return periodic_correction(encoder_m, self.screw_lead_m,
                                   self.coefficients_m if self.accepted else ())


@dataclass(frozen=True)
class _Signals:
    """One strut's signals, band-limited to where a mode shows, and the held-out split."""

    spectra: np.ndarray       # (p, F) spectra of [ẍ, lead terms...] (zero-padded, high-passed)
    accel: np.ndarray         # (N,) high-passed accelerometer
    freq: np.ndarray          # (F,) Hz
    sensor: np.ndarray        # (F,) the accelerometer's response
    subsets: tuple[np.ndarray, np.ndarray]  # (N,) bool: interleaved blocks, and the rest
    n: int
    gram: np.ndarray          # (F, p, p) Re(v^H v) per bin, v the bin's column spectra
    cross: np.ndarray         # (F, p) conj(v)·A per bin, A the accelerometer's spectrum
    energy: float             # Σ |A|² over the bins (one-sided)

    @classmethod
    def of(cls, encoder: np.ndarray, accel: np.ndarray, dt: float, lead_m: float,
           harmonics: int, band_hz: tuple[float, float], bandwidth_hz: float,
           order: int) -> _Signals:
        from scipy import signal

        # Absolute readings: every stretch, and the correction, share one phase reference.
        basis = periodic_basis(encoder, lead_m, harmonics)
        # The lead terms' accelerations, differentiated as the encoder's is.
        columns = [encoder_acceleration(encoder, dt)] + [
            encoder_acceleration(basis[:, j], dt) for j in range(basis.shape[1])]
        fs = 1.0 / dt
        # Only the band judged matters: a recording sampled far faster is looked at at
        # 4x its top (the sensor's own response is applied before, at the full rate).
        q = max(int(fs // (4.0 * band_hz[1])), 1)
        sos_low = signal.butter(4, band_hz[1], fs=fs, output="sos") if q > 1 else None
        # Below the band no mode shows; there the accelerometer's slow errors (tilt, gravity
        # at a pose slightly off) would decide the fit.
        sos = signal.butter(4, band_hz[0], "highpass", fs=fs, output="sos")

        def band(x: np.ndarray) -> np.ndarray:
            x = signal.sosfiltfilt(sos, x)
            return x if sos_low is None else signal.sosfiltfilt(sos_low, x)[::q]

        accel = band(accel - np.mean(accel))
        n = accel.size
        nfft = 2 * n  # zero-padded: the filtering is a linear convolution
        freq = np.fft.rfftfreq(nfft, dt * q)
        spectra = np.stack([np.fft.rfft(band(c), nfft) for c in columns])
        block = max(round(BLOCK_S / (dt * q)), 1)
        first = (np.arange(n) // block) % 2 == 0
        # For the search over modes, the whole recording's least squares in the frequency
        # domain (Parseval on the zero-padded record): each mode then costs a weighted sum
        # over the bins instead of inverse transforms. One-sided bins, DC and Nyquist aside,
        # count twice: a common factor that does not move the minimum.
        v = spectra.T
        a_spec = np.fft.rfft(accel, nfft)
        gram = np.real(np.conj(v)[:, :, None] * v[:, None, :])
        return cls(spectra, accel, freq, sensor_response(freq, bandwidth_hz, order),
                   (first, ~first), n, gram, np.conj(v) * a_spec[:, None],
                   float(np.real(np.vdot(a_spec, a_spec))))

    def whole_sse(self, f: float, zeta: float) -> tuple[np.ndarray, float]:
        """``(θ, SSE)`` of the whole recording through the mode ``(f, ζ)``, lead terms included
        (frequency-domain normal equations)."""
        ts = transmissibility(self.freq, f, zeta) * self.sensor
        normal = np.einsum("f,fij->ij", np.abs(ts) ** 2, self.gram)
        rhs = np.real(np.conj(ts) @ self.cross)
        try:
            theta = np.linalg.solve(normal, rhs)
        except np.linalg.LinAlgError:
            return np.zeros(rhs.size), self.energy
        return theta, float(self.energy - theta @ rhs)

    def regressors(self, f: float, zeta: float, lead: bool) -> np.ndarray:
        """``(N, p)`` the columns through the mode ``(f, ζ)`` and the sensor."""
        p = self.spectra.shape[0] if lead else 1
        ts = transmissibility(self.freq, f, zeta) * self.sensor
        return np.fft.irfft(self.spectra[:p] * ts, 2 * self.n, axis=1)[:, :self.n].T

    @staticmethod
    def solve(R: np.ndarray, a: np.ndarray) -> tuple[np.ndarray, float]:
        """``(θ, SSE)``: least squares of ``a ≈ R θ``."""
        theta, *_ = np.linalg.lstsq(R, a, rcond=None)
        r = a - R @ theta
        return theta, float(r @ r)


def _search(sig: _Signals, frequencies: np.ndarray, dampings: tuple[float, ...]
            ) -> tuple[float, float, np.ndarray]:
    """The mode ``(f [Hz], ζ, θ)`` of least whole-recording residual over the grid."""
    best = (np.nan, np.nan, np.zeros(1), np.inf)
    for f in frequencies:
        for zeta in dampings:
            theta, sse = sig.whole_sse(float(f), float(zeta))
            if sse < best[3]:
                best = (float(f), float(zeta), theta, sse)
    return best[:3]


def fit_lead_error(encoder_m: np.ndarray, accel_m_s2: np.ndarray, dt: float, *,
                   screw_lead_m: float, mode_range_hz: tuple[float, float],
                   harmonics: int = LEAD_HARMONICS, accel_bandwidth_hz: float = 0.0,
                   accel_bandwidth_order: int = 2) -> LeadErrorFit:
    """The periodic lead error of one strut from its encoder ``(N,)`` [m] and accelerometer
    ``(N,)`` [m/s², coupling and bias removed], sampled every ``dt`` [s].

    ``screw_lead_m`` is the screw's lead (the model file's); ``mode_range_hz``
    where the strut's mode may be (the search range, and the band judged).
    """
    encoder = np.asarray(encoder_m, dtype=float)
    accel = np.asarray(accel_m_s2, dtype=float)
    zeros = (0.0,) * (2 * harmonics)
    lo, hi = float(mode_range_hz[0]), min(float(mode_range_hz[1]), 0.45 / dt)

    def refused(reason: str, gains: tuple[float, float] = (np.nan, np.nan),
                mode: tuple[float, float] = (np.nan, np.nan)) -> LeadErrorFit:
        return LeadErrorFit(False, zeros, (np.inf,) * len(zeros), screw_lead_m, gains, *mode,
                            reason=reason)

    speed = np.abs(np.gradient(encoder, dt))
    # The first harmonic sets how far a mode still shapes the lead error; the band holds all.
    first_hz = float(np.percentile(speed, 99)) / screw_lead_m
    top_hz = harmonics * first_hz
    if top_hz < BAND[0] * lo:
        return refused(f"the strut never moves fast enough for its lead error to reach the "
                       f"mode band (k·v/lead up to {top_hz:.3g} Hz, band from {BAND[0] * lo:.3g} Hz)")
    # A mode far above the lead error's band passes it unchanged: the search need not go
    # further than a few times that band.
    top = min(hi, max(6.0 * first_hz, 1.02 * lo))
    grid = np.geomspace(lo, top, N_FREQUENCIES)
    sig = _Signals.of(encoder, accel, dt, screw_lead_m, harmonics,
                      (BAND[0] * lo, min(max(BAND[1] * top, 1.2 * top_hz), 0.45 / dt)),
                      accel_bandwidth_hz,
                      accel_bandwidth_order)
    # The mode through which both terms reach the accelerometer: the whole recording's best,
    # refined around the grid's.
    f0, z0, _ = _search(sig, grid, DAMPINGS)
    f, zeta, theta = _search(sig, f0 * np.geomspace(0.8, 1.25, 9),
                             tuple(z0 * np.geomspace(0.5, 2.0, 5)))
    # Held out: the lead terms fitted on one part, through that mode, must explain the other
    # part better than the motion's term alone fitted on the same part.
    R = sig.regressors(f, zeta, lead=True)
    fits, gains = [], []
    for rows, other in (sig.subsets, sig.subsets[::-1]):
        with_lead, _ = sig.solve(R[rows], sig.accel[rows])
        alone, _ = sig.solve(R[rows][:, :1], sig.accel[rows])
        fits.append(with_lead[1:])
        e_lead = sig.accel[other] - R[other] @ with_lead
        e_alone = sig.accel[other] - R[other][:, :1] @ alone
        gains.append(1.0 - float(e_lead @ e_lead) / max(float(e_alone @ e_alone), 1e-300))
    gain = (float(gains[0]), float(gains[1]))
    if not min(gain) >= MIN_GAIN:
        return refused("a lead error fitted on one part of the recording does not explain the "
                       f"other part (residual removed {gain[0]:.2%}, {gain[1]:.2%}; at least "
                       f"{MIN_GAIN:.0%} needed)", gain, (f, zeta))
    difference = np.linalg.norm(fits[0] - fits[1])
    scale = max(np.linalg.norm(fits[0]), np.linalg.norm(fits[1]))
    if not difference <= AGREEMENT * scale:
        return refused(f"the two parts find different lead errors ({difference * 1e6:.2g} um "
                       f"apart, {scale * 1e6:.2g} um the larger)", gain, (f, zeta))
    stds = np.maximum(np.abs(fits[0] - fits[1]) / 2.0, 1e-9)
    return LeadErrorFit(True, tuple(float(c) for c in theta[1:]), tuple(float(s) for s in stds),
                        float(screw_lead_m), gain, f, zeta)
