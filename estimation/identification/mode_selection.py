"""Which structural mode the recording shows, fitted on one part and checked on another.

The likelihood fit of :mod:`~estimation.identification.fit` is only as right
as the filter model it maximises: an accelerometer error the model lacks
(scale factor, cross-axis, a screw's lead error seen at speed/lead Hz) is
explained best by a light, low mode that lets the accelerometer drift away
from the encoder, and the fused length then runs away (a 3 Hz "mode" for a
22 Hz strut). The measured frequency response from the encoder-derived
acceleration to the accelerometer needs no filter model: the mode is where
its transmissibility ``(ω² + 2ζωs)/(s² + 2ζωs + ω²)`` peaks.

:func:`select_mode` fits that transmissibility (seen through the
accelerometer's own low-pass) to the response of each half of the recording
and accepts a mode only when the fit of one half explains the other half's
response clearly better than a rigid strut does (held-out, with a margin),
both halves agree, and the mode is inside the strut's physically stated
range, not at its edge. Sub- and super-harmonics of each peak and the
likelihood fit's own mode are candidates too, so the best-explained peak
wins, not the first. Each residual is weighted by the coherence's own
variance of the ``H1`` estimate, ``(1 - γ²) / (2 K γ²)`` for ``K`` averaged
segments (Bendat & Piersol), so the frequency and damping get finite
standard deviations from the data, or none at all.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from estimation.identification.frequency import (
    measure_frf,
    mode_guess,
    sensor_response,
    transmissibility,
)

__all__ = [
    "CONTRADICTION",
    "DEFAULT_MODE_RANGE_HZ",
    "HELD_OUT_MARGIN",
    "LOCAL_BAND",
    "ModeSelection",
    "ResponseHalves",
    "local_band",
    "mode_rejection",
    "response_misfit",
    "select_mode",
]

#: The default physically stated range of a strut's axial mode [Hz]: wide (any strut a
#: machine tool, positioning or simulator hexapod carries sits above 10 Hz; the upper
#: end is the recording's, 0.45 × its sample rate, whichever is lower).
DEFAULT_MODE_RANGE_HZ = (10.0, 10000.0)
#: A mode is accepted when its held-out misfit is at most this fraction of a rigid strut's.
HELD_OUT_MARGIN = 0.85
#: The band around a mode where its response is judged, as multiples of its frequency.
LOCAL_BAND = (0.6, 1.5)
#: The likelihood fit's mode is refused only when its held-out misfit exceeds this multiple
#: of a rigid strut's: the response contradicts it. Looser than :data:`HELD_OUT_MARGIN`,
#: which the response's own mode must meet to replace it: the likelihood uses both channels
#: and every sample, the response only what is coherent near the mode.
CONTRADICTION = 2.0
#: Relative distance from the edge of the range within which a mode counts as at the edge.
EDGE = 0.03
#: Largest relative std of the mode frequency that still counts as identified.
MAX_FREQUENCY_REL_STD = 0.1
#: Bins whose coherence is below this carry no weight.
MIN_COHERENCE = 0.1


@dataclass(frozen=True)
class ModeSelection:
    """The mode a recording shows, or why it shows none.

    Attributes
    ----------
    accepted
        True when the mode passed every test; then the values below hold.
    frequency_hz, damping
        The mode [Hz] and its damping ratio [-] (the best candidate, accepted or not).
    frequency_std, damping_std
        Their standard deviations (same units; ``inf`` when unconstrained).
    held_out
        ``(2,)`` misfit of the candidate on each half it was not fitted on, as a
        fraction of a rigid strut's there (``< HELD_OUT_MARGIN`` to be accepted).
    reason
        Why it was not accepted (empty when accepted).
    """

    accepted: bool
    frequency_hz: float
    damping: float
    frequency_std: float
    damping_std: float
    held_out: tuple[float, float]
    reason: str = ""


@dataclass(frozen=True)
class _Response:
    freq: np.ndarray
    H: np.ndarray
    sigma: np.ndarray  # std of each of log|H| and arg H [-, rad]

    @classmethod
    def measure(cls, acc_enc: np.ndarray, acc: np.ndarray, dt: float, segment_s: float,
                band_hz: tuple[float, float]) -> _Response:
        freq, H, coh = measure_frf(acc_enc, acc, dt, segment_s=segment_s)
        n_seg = max(2.0 * acc.size / round(segment_s / dt) - 1.0, 1.0)
        keep = ((freq >= band_hz[0]) & (freq <= band_hz[1]) & (coh >= MIN_COHERENCE)
                & np.isfinite(H) & (np.abs(H) > 0))
        coh = np.clip(coh[keep], MIN_COHERENCE, 0.999)
        sigma = np.sqrt((1.0 - coh) / (2.0 * n_seg * coh))
        return cls(freq[keep], H[keep], sigma)

    def residual(self, model: np.ndarray) -> np.ndarray:
        r = np.log(self.H / model)
        return np.concatenate([r.real, np.angle(np.exp(1j * r.imag))]) / np.tile(self.sigma, 2)


def response_misfit(response: _Response, frequency_hz: float, damping: float,
                    sensor: np.ndarray | None = None, band: np.ndarray | None = None) -> float:
    """χ² of the transmissibility of ``(frequency_hz, damping)`` against ``response``
    (``frequency_hz = inf``: a rigid strut, the sensor's response alone), over the
    bins ``band`` ``(F,)`` bool (default all)."""
    sensor = np.ones(response.freq.shape, complex) if sensor is None else sensor
    model = sensor if not np.isfinite(frequency_hz) else transmissibility(
        response.freq, frequency_hz, damping) * sensor
    r = response.residual(model)
    if band is not None:
        r = r[np.tile(band, 2)]
    return float(r @ r)


def local_band(freq_hz: np.ndarray, frequency_hz: float) -> np.ndarray:
    """Bins ``(F,)`` of ``freq_hz`` where a mode at ``frequency_hz`` shows (:data:`LOCAL_BAND`)."""
    return (freq_hz >= LOCAL_BAND[0] * frequency_hz) & (freq_hz <= LOCAL_BAND[1] * frequency_hz)


def _fit(response: _Response, sensor: np.ndarray, start_hz: float, start_damping: float,
         range_hz: tuple[float, float]) -> tuple[float, float, float, float, float]:
    """Least-squares transmissibility fit around ``start_hz``: ``(f, ζ, std f, std ζ, χ²)``.

    Fitted on the start's local band, the frequency kept inside it, so a
    peak elsewhere (a lead error's) cannot pull the fit away from this one.
    """
    band = local_band(response.freq, start_hz)
    band2 = np.tile(band, 2)
    if band.sum() < 3:
        return start_hz, start_damping, np.inf, np.inf, np.inf
    lo = max(range_hz[0], LOCAL_BAND[0] * start_hz / 0.9)
    hi = min(range_hz[1], LOCAL_BAND[1] * start_hz * 0.9)
    if not lo < hi:
        return start_hz, start_damping, np.inf, np.inf, np.inf

    def fun(theta: np.ndarray) -> np.ndarray:
        f, zeta = np.exp(theta)
        return response.residual(transmissibility(response.freq, f, zeta) * sensor)[band2]

    x0 = np.log([np.clip(start_hz, lo * 1.001, hi * 0.999), np.clip(start_damping, 0.0021, 0.49)])
    sol = least_squares(fun, x0, bounds=(np.log([lo, 0.002]), np.log([hi, 0.5])), x_scale=0.1)
    f, zeta = np.exp(sol.x)
    chi2 = float(sol.fun @ sol.fun)
    dof = max(sol.fun.size - 2, 1)
    try:
        cov = np.linalg.inv(sol.jac.T @ sol.jac) * max(chi2 / dof, 1.0)
        f_std, z_std = f * np.sqrt(cov[0, 0]), zeta * np.sqrt(cov[1, 1])
    except np.linalg.LinAlgError:
        f_std = z_std = np.inf
    if not (np.isfinite(f_std) and np.isfinite(z_std)):
        f_std = z_std = np.inf
    return float(f), float(zeta), float(f_std), float(z_std), chi2


#: Log-spaced starts of the response fit over the mode range, besides the peaks.
N_STARTS = 16


def _starts(response: _Response, range_hz: tuple[float, float],
            extra_hz: tuple[float, ...]) -> list[tuple[float, float]]:
    lo, hi = range_hz
    guess = mode_guess(response.freq, response.H, np.ones_like(response.sigma), band_hz=range_hz)
    starts = [(guess.frequency_hz, guess.damping)]
    for f in (guess.frequency_hz / 2, guess.frequency_hz * 2, *extra_hz,
              *np.geomspace(lo, hi, N_STARTS)):
        starts.append((float(f), 0.03))
    return [(f, z) for f, z in starts if lo <= f <= hi]


@dataclass(frozen=True)
class ResponseHalves:
    """The measured response of each half of a recording, for held-out checks.

    Build with :meth:`measure`; :meth:`misfit` scores a mode on both halves.
    """

    halves: tuple[_Response, _Response]
    sensors: tuple[np.ndarray, np.ndarray]
    whole: _Response
    whole_sensor: np.ndarray
    range_hz: tuple[float, float]

    @classmethod
    def measure(cls, acc_encoder: np.ndarray, accel: np.ndarray, dt: float, *,
                mode_range_hz: tuple[float, float], accel_bandwidth_hz: float = 0.0,
                accel_bandwidth_order: int = 2) -> ResponseHalves:
        """Responses of the two halves and of the whole of ``(N,)`` ``acc_encoder`` → ``accel``."""
        lo, hi = float(mode_range_hz[0]), min(float(mode_range_hz[1]), 0.45 / dt)
        half = accel.size // 2
        segment_s = min(1.0, 0.4 * half * dt)
        band = (lo / 1.5, min(hi * 1.5, 0.45 / dt))
        halves = tuple(_Response.measure(acc_encoder[s], accel[s], dt, segment_s, band)
                       for s in (slice(0, half), slice(half, None)))
        whole = _Response.measure(acc_encoder, accel, dt, segment_s, band)

        def sensor(r: _Response) -> np.ndarray:
            return sensor_response(r.freq, accel_bandwidth_hz, accel_bandwidth_order)

        return cls(halves, (sensor(halves[0]), sensor(halves[1])), whole, sensor(whole), (lo, hi))

    @property
    def usable(self) -> bool:
        """Both halves hold enough coherent bins to fit and check a mode."""
        return self.range_hz[0] < self.range_hz[1] and min(h.freq.size for h in self.halves) >= 4

    def misfit(self, frequency_hz: float, damping: float) -> tuple[float, float]:
        """Misfit of the mode on each half, as a fraction of a rigid strut's there.

        Judged where a mode shows, around it (:data:`LOCAL_BAND` × its
        frequency): far above a mode the strut end is driven by what the
        encoder does not see (the nut's lead error at speed/lead Hz), which no
        mode explains and which would otherwise decide between them.
        """
        out = []
        for h, s in zip(self.halves, self.sensors, strict=True):
            band = local_band(h.freq, frequency_hz)
            if band.sum() < 3:
                out.append(np.inf)
                continue
            rigid = response_misfit(h, np.inf, 0.0, s, band)
            out.append(response_misfit(h, frequency_hz, damping, s, band) / max(rigid, 1e-300))
        return (float(out[0]), float(out[1]))


def select_mode(halves: ResponseHalves, *, candidates_hz: tuple[float, ...] = ()) -> ModeSelection:
    """The structural mode of one strut from its measured frequency response.

    Each half's response is fitted around each start (its peak, the peak's
    sub- and super-harmonic, ``candidates_hz`` and a log-spaced grid over the
    range); every fit of one half is scored on the other half (held-out), and
    the best survives. The better-validated half's fit must pass
    :func:`mode_rejection`; the whole recording's response, fitted from it,
    gives the values and must agree with it within 10 %.

    Parameters
    ----------
    halves
        The recording's responses (:meth:`ResponseHalves.measure`), which also
        fix the strut's mode range.
    candidates_hz
        Further mode frequencies to start from (e.g. the likelihood fit's) [Hz].
    """
    lo, hi = halves.range_hz
    none = (np.inf, np.inf)
    if not lo < hi:
        return ModeSelection(False, np.nan, np.nan, np.inf, np.inf, none,
                             f"mode range [{lo:.3g}, {hi:.3g}] Hz is empty at this sample rate")
    if not halves.usable:
        return ModeSelection(False, np.nan, np.nan, np.inf, np.inf, none,
                             "no coherent response between encoder and accelerometer near "
                             f"[{lo:.3g}, {hi:.3g}] Hz")
    fits = []
    for i, (resp, sensor) in enumerate(zip(halves.halves, halves.sensors, strict=True)):
        # Each start's fit on this half competes on the other half: held-out.
        best, best_score = None, np.inf
        for start in _starts(resp, (lo, hi), candidates_hz):
            fit = _fit(resp, sensor, *start, (lo, hi))
            if not np.isfinite(fit[4]):
                continue
            score = halves.misfit(fit[0], fit[1])[1 - i]
            if score < best_score:
                best, best_score = fit, score
        if best is None:
            return ModeSelection(False, np.nan, np.nan, np.inf, np.inf, none,
                                 f"no peak of the response inside [{lo:.3g}, {hi:.3g}] Hz")
        fits.append((best, best_score))
    held_out = (float(fits[0][1]), float(fits[1][1]))
    # The better-validated half's fit leads; the whole recording refines it and must agree.
    reason = ""
    for start, score in sorted(fits, key=lambda fv: fv[1]):
        f, zeta, f_std, z_std, _ = _fit(halves.whole, halves.whole_sensor, start[0], start[1],
                                        (lo, hi))
        reason = mode_rejection(f, f_std, (score, score), halves.range_hz)
        if not reason and abs(f - start[0]) > 0.1 * f:
            reason = f"the whole recording ({f:.3g} Hz) disagrees with its half ({start[0]:.3g} Hz)"
        if not reason:
            break
    return ModeSelection(not reason, f, zeta, f_std, z_std, held_out, reason)


def mode_rejection(frequency_hz: float, frequency_std: float, held_out: tuple[float, float],
                   range_hz: tuple[float, float], *, limit: float = HELD_OUT_MARGIN) -> str:
    """Why a mode is not accepted ("" when it is): held-out misfit above ``limit``, outside
    or at the edge of the range, frequency not constrained.

    The one rule for every candidate; ``limit`` is :data:`HELD_OUT_MARGIN` for the
    response's own mode and :data:`CONTRADICTION` for the likelihood fit's.
    """
    lo, hi = range_hz
    if not max(held_out) <= limit:
        return (f"the mode at {frequency_hz:.3g} Hz does not explain the response of the part "
                f"of the recording it was not fitted on (misfit {max(held_out):.2f} of a rigid "
                f"strut's; accepted at most {limit})")
    if not (lo * (1 + EDGE) < frequency_hz < hi * (1 - EDGE)):
        return f"mode {frequency_hz:.3g} Hz at or beyond the edge of its range [{lo:.3g}, {hi:.3g}] Hz"
    if not frequency_std < MAX_FREQUENCY_REL_STD * frequency_hz:
        return f"mode frequency not constrained by the data (std {frequency_std:.2g} Hz)"
    return ""
