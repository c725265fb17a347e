"""Fault kinds, the detectors' thresholds and the report of a batch detection.

Every threshold is derived from the sensor data sheet (:class:`AccelerometerSpec`,
:class:`EncoderSpec`) or from physics, through the factors of :class:`FaultSpec`;
none is fitted to a simulation. :func:`fault_thresholds` states each one.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from estimation.correction.rests import rest_intervals
from estimation.errors import ConfigError
from estimation.sensors.accelerometer import AccelerometerSpec
from estimation.sensors.encoder import EncoderSpec
from estimation.sensors.units import STANDARD_GRAVITY

__all__ = ["ACCEL_FAULTS", "ENCODER_FAULTS", "FaultReport", "FaultSpec", "FaultThresholds",
           "SensorFault", "fault_thresholds"]


class SensorFault(enum.IntFlag):
    """One bit per fault kind of a strut's sensors."""

    ACCEL_STUCK = 1
    ACCEL_SIGN_FLIP = 2
    ACCEL_SCALE = 4
    ACCEL_DROPOUT = 8
    ACCEL_NOISE = 16
    ENCODER_JUMP = 32
    ENCODER_STUCK = 64
    ENCODER_SLIP = 128
    ENCODER_NOISE = 256
    ENCODER_LAG = 512
    ACCEL_DELAY = 1024


#: Faults that make the accelerometer unusable for fusion.
ACCEL_FAULTS = (SensorFault.ACCEL_STUCK | SensorFault.ACCEL_SIGN_FLIP | SensorFault.ACCEL_SCALE
                | SensorFault.ACCEL_DROPOUT | SensorFault.ACCEL_NOISE | SensorFault.ACCEL_DELAY)

#: Faults of the encoder's reading (the strut is flagged; the encoder stays the trusted sensor,
#: its doubtful stretches are bounded by :func:`~estimation.faults.encoder_step_spans`).
ENCODER_FAULTS = (SensorFault.ENCODER_JUMP | SensorFault.ENCODER_STUCK | SensorFault.ENCODER_SLIP
                  | SensorFault.ENCODER_NOISE | SensorFault.ENCODER_LAG)


@dataclass(frozen=True)
class FaultSpec:
    """Windows and factors of the detectors (SI units; all > 0).

    Attributes
    ----------
    stuck_window_s
        Trailing window of the flat-line test [s]: a live sensor shows its
        noise floor within a few of its own bandwidth's periods.
    stuck_noise_fraction
        Flat line when the window's std is below this fraction of the
        data-sheet noise floor (or the window holds one ADC code only).
    window_s
        Trailing window of the noise, sign and scale tests [s]: long enough to
        hold a move's acceleration phase at the ``band_hz`` the tests use.
    band_hz
        Low-pass corner [Hz] of the encoder's second derivative and of the
        accelerometer for the sign/scale test: the encoder's differentiated
        quantisation noise grows as f², and below a quarter of the strut's
        lowest mode the strut end follows the motor within 7 %.
    motion_snr
        The sign/scale test judges a window only when the encoder-derived
        acceleration's std exceeds this many times the low-passed sensor noise.
    sign_gain
        Sign flip when the fitted gain accel/encoder is below ``-sign_gain``.
    scale_tolerance
        Scale fault when the fitted gain is outside ``[1/(1+tol), 1+tol]``: it
        must cover the mode's transmissibility in the band (<= 7 %), the
        scale error and drift of the data sheet and the fit's noise.
    noise_factor
        Noise fault when the broadband noise amplitude over ``window_s``
        exceeds this many times the data sheet's (white through the sensor
        response + vibration + quantisation): the median over frequency bins
        above ``band_hz`` of the periodogram / data-sheet density, so the
        narrow peak of a ringing mode and the move itself do not count.
    dropout_run_s
        Exact zeros or rail values count as a dropout when they last this
        long [s]: a live sensor's noise (>= 1 ADC step per sample for the
        paper's sensor) rarely repeats one code for several samples, and a
        single rail sample is a saturation, flagged as such elsewhere.
    jump_acceleration_factor
        Encoder jump when ``|Δ²x|/dt²`` exceeds this many times the
        accelerometer's range (a motor acceleration the strut-end sensor could
        not even measure) plus ``jump_counts`` counts of quantisation.
    jump_counts
        Quantisation allowance of the jump test [counts].
    decide_every_s
        The window tests decide every this long [s] (the dropout and jump
        tests every sample): a window of ``window_s`` moves little in 10 ms,
        and judging every sample made the detectors the cost of a batch run.
    slip_counts
        Encoder slip (lost or gained counts, a step the accelerometer did
        not see) when the third difference ``|Δ³x|`` exceeds this many
        counts plus what the accelerometer's own change explains,
        ``|Δa|·dt²``: a motor driven by a servo moves smoothly at the sample
        rate, so its ``Δ³x`` is its quantisation, at most 4 counts (±½ count
        on readings weighted 1, 3, 3, 1); a step of ``s`` counts gives
        ``s, -2s, s``. Readings taken off their nominal instants (a jittered
        clock: ``detect_faults(..., timestamps=)``) move by ``v·ε``; the test
        allows ``|v|·(|ε_k| + 3|ε_{k-1}| + 3|ε_{k-2}| + |ε_{k-3}|)`` more.
    stuck_counts
        Encoder stuck when its reading spans at most this many counts over
        ``window_s`` while the low-passed accelerometer shows motion the
        low-passed encoder does not (``stuck_snr``); it counts healthy again
        once the reading spans more within ``stuck_window_s``.
    stuck_snr
        That motion: the std over the second half of ``window_s`` (the first
        lets the low-pass settle) of the low-passed accelerometer less the
        low-passed encoder acceleration above this many times the low-passed
        data-sheet noise, and the encoder's own std below half the
        accelerometer's (a delay between the two leaves a move's decay in
        both). Below ``band_hz`` the strut end follows the motor (the premise
        of the sign and scale tests), so in-band motion of the end that the
        motor does not show is a stuck encoder, or a fault of the
        accelerometer itself: the test does not decide within ``window_s`` of
        a dropout, flat line or noise of the accelerometer. A window of 0.25 s
        at 5 Hz has ~2.5 degrees of freedom; noise alone reaches 4σ in fewer
        than 1e-7 of them.
    encoder_noise_factor
        Encoder noise when the median ``|Δ³x|`` over ``window_s`` exceeds
        this many times that of its quantisation (``0.674·√(20/12)`` counts:
        white uniform quantisation through ``Δ³``): beyond the resolution,
        which is all a healthy encoder shows at the sample rate.
    lag_tolerance_s
        Delay between encoder and accelerometer: over ``window_s`` while the
        strut moves, the least-squares fit of the low-passed accelerometer
        on the low-passed encoder acceleration and its derivative,
        ``a ≈ g·e + h·ė``, gives the delay ``τ = -h/g`` of the accelerometer
        behind the encoder. ``ENCODER_LAG`` when ``τ < -lag_tolerance_s``,
        ``ACCEL_DELAY`` when ``τ > lag_tolerance_s``. It must cover the
        physical lag of the strut end behind the motor below ``band_hz``
        (``2ζ/ω`` of the mode: ≤ 3 ms for a 10 Hz mode with ζ = 0.1), the
        sensor's own group delay (< 1 ms at 300 Hz) and the estimate's
        spread: a 0.25 s window at 5 Hz holds ~2.5 independent samples, and
        the nut's slow offset from the motor (lead error, backlash, in band)
        moves ``τ`` by up to ±11 ms on the twins at the motion the test
        judges. A 20-sample encoder lag at 1 kHz reads -20 ± 9 ms; shorter
        delays (a 10-sample accelerometer delay reads +3 to +20 ms) are
        inside the tolerance and left to the filters' gates.
    lag_release_s
        A lag decision is undone by a window whose ``|τ|`` is below this
        (between the two the previous decision is kept: a spread estimate
        near the tolerance does not make the flag flicker).
    lag_motion_factor
        The lag test judges a window only when the low-passed encoder and
        accelerometer each move by this many times the ``motion_snr``
        threshold: the estimate's spread grows as the motion weakens
        (±16 ms on the twins at 1.7 times it).
    """

    stuck_window_s: float = 0.05
    stuck_noise_fraction: float = 0.1
    window_s: float = 0.25
    band_hz: float = 5.0
    motion_snr: float = 10.0
    sign_gain: float = 0.5
    scale_tolerance: float = 0.3
    noise_factor: float = 5.0
    dropout_run_s: float = 0.005
    jump_acceleration_factor: float = 1.0
    jump_counts: float = 4.0
    decide_every_s: float = 0.01
    slip_counts: float = 4.0
    stuck_counts: float = 1.0
    stuck_snr: float = 4.0
    encoder_noise_factor: float = 5.0
    lag_tolerance_s: float = 0.015
    lag_release_s: float = 0.005
    lag_motion_factor: float = 2.0

    def __post_init__(self) -> None:
        for name in self.__dataclass_fields__:
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
                raise ConfigError(f"FaultSpec.{name}: {value!r}; expected a finite number > 0")
        if self.stuck_noise_fraction >= 1.0:
            raise ConfigError(f"FaultSpec.stuck_noise_fraction: {self.stuck_noise_fraction!r}; "
                              "expected in (0, 1)")
        if self.lag_release_s > self.lag_tolerance_s:
            raise ConfigError(f"FaultSpec.lag_release_s: {self.lag_release_s!r}; expected at "
                              f"most lag_tolerance_s ({self.lag_tolerance_s!r})")


@dataclass(frozen=True)
class FaultThresholds:
    """Thresholds in SI units and samples for one sample period (see :func:`fault_thresholds`)."""

    dt: float
    n_stuck: int
    n_window: int
    n_decide: int
    stuck_std_m_s2: float
    lsb_m_s2: float
    rail_m_s2: float
    n_dropout: int
    noise_psd: np.ndarray
    noise_ratio: float
    motion_std_m_s2: float
    jump_m: float
    band_hz: float
    sign_gain: float
    scale_log: float
    slip_m: float
    stuck_m: float
    stuck_motion_m_s2: float
    encoder_noise_m: float
    lag_s: float
    lag_release_s: float
    lag_motion_m_s2: float


def fault_thresholds(spec: FaultSpec, accelerometer: AccelerometerSpec, dt: float,
                     encoder: EncoderSpec | None = None) -> FaultThresholds:
    """Turn ``spec`` and the data sheets into thresholds at the sample period ``dt`` [s].

    * Noise floor (stuck test): white density over the sensor bandwidth
      (capped at Nyquist), the vibration rms and the ADC step (``LSB²/12``).
    * Noise density (noise test): the same terms per frequency, white through
      the sensor's Butterworth response, vibration as a sampled first-order
      Gauss–Markov (AR(1)) process, quantisation white.
    * Low-passed noise (motion threshold of the sign/scale test): the same
      terms restricted to ``band_hz``.
    * Rail: the range less one ADC step. Jump: the accelerometer range times
      ``dt²`` (times ``jump_acceleration_factor``) plus ``jump_counts`` counts
      of ``encoder.resolution_m`` (no count allowance without an encoder spec).
    * Encoder tests (slip, stuck, noise): counts of ``encoder.resolution_m``;
      without an encoder spec they do not run (their thresholds are inf).
    * Lag: ``lag_tolerance_s`` and ``lag_release_s`` as they are.
    """
    if not (math.isfinite(dt) and dt > 0):
        raise ConfigError(f"dt: {dt!r}; expected a sample period > 0 s")
    fs = 1.0 / dt
    g = STANDARD_GRAVITY
    white_bw = min(accelerometer.bandwidth_hz, 0.5 * fs)
    white = accelerometer.noise_density_g_per_sqrt_hz * g
    vib = accelerometer.vibration_noise_g * g
    lsb = accelerometer.lsb_m_s2
    floor = math.sqrt(white**2 * white_bw + vib**2 + lsb**2 / 12)
    band = min(spec.band_hz, white_bw)
    vib_band = vib * math.sqrt(2.0 / math.pi * math.atan(band / max(accelerometer.vibration_corner_hz,
                                                                     1e-12)))
    noise_band = math.sqrt(white**2 * band + vib_band**2 + lsb**2 / 12)
    res = encoder.resolution_m if encoder is not None else 0.0
    n_window = max(16, round(spec.window_s * fs))
    return FaultThresholds(
        dt=dt, n_stuck=max(3, round(spec.stuck_window_s * fs)), n_window=n_window,
        n_decide=max(1, round(spec.decide_every_s * fs)),
        stuck_std_m_s2=spec.stuck_noise_fraction * floor, lsb_m_s2=lsb,
        rail_m_s2=accelerometer.range_m_s2 - lsb, n_dropout=max(1, round(spec.dropout_run_s * fs)),
        noise_psd=_datasheet_psd(accelerometer, fs, n_window, spec.band_hz),
        noise_ratio=spec.noise_factor**2 * math.log(2.0),
        motion_std_m_s2=spec.motion_snr * noise_band,
        jump_m=spec.jump_acceleration_factor * accelerometer.range_m_s2 * dt * dt
        + spec.jump_counts * res, band_hz=spec.band_hz, sign_gain=spec.sign_gain,
        scale_log=math.log1p(spec.scale_tolerance),
        slip_m=spec.slip_counts * res if res > 0 else math.inf,
        stuck_m=spec.stuck_counts * res if res > 0 else -math.inf,
        stuck_motion_m_s2=spec.stuck_snr * noise_band,
        encoder_noise_m=spec.encoder_noise_factor * 0.674 * math.sqrt(20 / 12) * res
        if res > 0 else math.inf,
        lag_s=spec.lag_tolerance_s, lag_release_s=spec.lag_release_s,
        lag_motion_m_s2=spec.lag_motion_factor * spec.motion_snr * noise_band)


def _datasheet_psd(accelerometer: AccelerometerSpec, fs: float, n: int, band_hz: float
                   ) -> np.ndarray:
    # One-sided density [(m/s²)²/Hz] at the rfft bins of an n-sample window; NaN
    # marks the bins the noise test leaves out (the move's band and DC).
    from scipy import signal

    f = np.fft.rfftfreq(n, 1.0 / fs)
    g = STANDARD_GRAVITY
    white = (accelerometer.noise_density_g_per_sqrt_hz * g) ** 2
    # First-order Gauss–Markov noise sampled at fs: the AR(1) density (it keeps
    # its aliased floor, which the continuous 1/f² law misses near Nyquist).
    phi = math.exp(-2 * math.pi * accelerometer.vibration_corner_hz / fs)
    vib = ((accelerometer.vibration_noise_g * g) ** 2 * (1 - phi * phi) * 2 / fs
           / np.abs(1 - phi * np.exp(-2j * np.pi * f / fs)) ** 2)
    if accelerometer.bandwidth_hz < 0.5 * fs:
        sos = signal.butter(accelerometer.bandwidth_order, accelerometer.bandwidth_hz, fs=fs,
                            output="sos")
        h2 = np.abs(signal.sosfreqz(sos, worN=f, fs=fs)[1]) ** 2
    else:
        h2 = np.ones_like(f)
    psd = (white + vib) * h2 + accelerometer.lsb_m_s2**2 / 6 / fs
    psd[f <= max(band_hz, 4 * fs / n)] = np.nan
    psd[-1] = np.nan  # Nyquist bin: half the degrees of freedom of the others
    return psd


@dataclass(frozen=True, eq=False)
class FaultReport:
    """Outcome of :func:`~estimation.faults.detect_faults`.

    Attributes
    ----------
    bits
        ``(..., N)`` int :class:`SensorFault` bits per sample, causal: the
        decision at sample ``k`` uses samples ``<= k`` only (what
        :class:`~estimation.faults.FaultMonitor` returns).
    offline_bits
        ``(..., N)`` the same faults, each interval extended back over the
        evidence window that decided it (for offline use: the samples the
        causal decision had to wait for).
    dt
        Sample period [s].
    """

    bits: NDArray[np.int64]
    offline_bits: NDArray[np.int64]
    dt: float

    def window(self, start: int, stop: int) -> FaultReport:
        """The report of samples ``start:stop`` only."""
        return FaultReport(bits=self.bits[..., start:stop],
                           offline_bits=self.offline_bits[..., start:stop], dt=self.dt)

    def intervals(self, kind: SensorFault, strut: int | None = None,
                  *, offline: bool = False) -> list[tuple[int, int]]:
        """``[start, stop)`` sample ranges where ``kind`` is set (``strut``: leading index)."""
        bits = self.offline_bits if offline else self.bits
        row = bits if strut is None else bits[strut]
        if row.ndim != 1:
            raise ConfigError(f"strut: {strut!r} for bits of shape {bits.shape}; expected an "
                              "index into the leading axis")
        return [(int(a), int(b)) for a, b in rest_intervals((row & int(kind)) != 0)]

    def summary(self) -> str:
        """One line per fault kind (and strut): count of intervals, samples and first onset."""
        rows = self.bits.reshape(-1, self.bits.shape[-1])
        lines = []
        for kind in SensorFault:
            parts = []
            for i, row in enumerate(rows):
                spans = rest_intervals((row & int(kind)) != 0)
                if spans.shape[0]:
                    who = f"strut {i + 1}: " if rows.shape[0] > 1 else ""
                    n = int((spans[:, 1] - spans[:, 0]).sum())
                    parts.append(f"{who}{spans.shape[0]} interval(s), {n} samples, first at "
                                 f"sample {spans[0, 0]} ({spans[0, 0] * self.dt:.3f} s)")
            lines.append(f"{kind.name}: " + ("; ".join(parts) if parts else "none"))
        return "\n".join(lines)
