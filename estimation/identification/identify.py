"""Identify one strut's filter model from its own recording.

:func:`identify_strut` chains the steps of this package: checks of the
recording; bias and accelerometer noise from the first rest; the measured
frequency response and its peak (:mod:`~estimation.identification.frequency`);
the likelihood fit started from a frequency scan and that peak
(:mod:`~estimation.identification.fit`); a consistency step that widens the
accelerometer variance until the in-motion NIS is 1; the excitation test;
the scale factor. What the data cannot tell keeps the conservative prior of
:func:`conservative_spec`, and says so.
"""

from __future__ import annotations

from dataclasses import fields, replace

import numpy as np
from numpy.typing import ArrayLike

from estimation.correction.rests import detect_rests
from estimation.errors import DataError, EstimationError
from estimation.filters.models import StrutModelSpec
from estimation.identification.accel_terms import rest_noise, scale_factor
from estimation.identification.fit import FITTED, fit_spec, parameter_bounds
from estimation.identification.frequency import (
    FrequencyResponse,
    encoder_acceleration,
    measure_frf,
    mode_guess,
    sensor_response,
    transmissibility,
)
from estimation.identification.lead_error import LeadErrorFit, fit_lead_error
from estimation.identification.likelihood import innovation_log_likelihood, steady_innovations
from estimation.identification.mode_selection import (
    CONTRADICTION,
    DEFAULT_MODE_RANGE_HZ,
    ResponseHalves,
    mode_rejection,
    select_mode,
)
from estimation.identification.result import ParameterEstimate, StrutIdentification
from estimation.sensors.validation import as_time, sample_period

__all__ = ["clipped_samples", "conservative_spec", "identify_strut"]

#: Shortest recording identification accepts [s].
MIN_DURATION_S = 1.0
#: Relative std of the mode frequency above which the mode counts as not identified.
MAX_FREQUENCY_REL_STD = 0.1
#: Log-likelihood gain [nats per moving sample] the mode must bring over a rigid strut.
MIN_GAIN_PER_SAMPLE = 0.01
#: NIS gate of the filter the model is made for (χ², 1 dof, 99.73 %: ``fuse_strut``'s default).
GATE_NIS = 9.0
#: Fraction of moving samples allowed beyond :data:`GATE_NIS` after the consistency step.
GATE_TAIL = 0.003
#: Rest kept on each side of the motion in the likelihood window [s].
WINDOW_PAD_S = 0.3
#: Floor of the conservative accelerometer variance [(m/s²)²]: (10 m/s²)², about (1 g)².
CONSERVATIVE_R_ACCEL = 100.0
#: Consecutive samples at the recording's extreme value that mark a clipped sensor.
CLIP_RUN = 3


def clipped_samples(accel_m_s2: np.ndarray) -> int:
    """Number of samples of ``accel_m_s2`` ``(N,)`` in runs of ``CLIP_RUN`` or more
    equal values at its maximum or minimum: the sensor held at a rail."""
    count = 0
    for rail in (np.max(accel_m_s2), np.min(accel_m_s2)):
        at = np.concatenate([[0], (accel_m_s2 == rail).astype(np.int8), [0]])
        edges = np.flatnonzero(np.diff(at))
        runs = edges[1::2] - edges[::2]
        count += int(runs[runs >= CLIP_RUN].sum())
    return count


#: The fields that make a strut model the conservative one (:func:`conservative_spec`): a
#: rigid, critically damped strut without unmodelled forces. No identification returns them
#: (a fitted mode lies inside the strut's mode range and ``q_mode`` is fitted > 0), so they
#: mark a strut that runs the conservative model wherever its spec went (a model file too).
CONSERVATIVE_MARKS = {"mode_frequency_hz": 1000.0, "mode_damping": 0.7, "q_jerk": 1e4,
                      "q_mode": 0.0}


def is_conservative(spec: StrutModelSpec) -> bool:
    """True when ``spec`` is the conservative model of :func:`conservative_spec` (its marks)."""
    return all(getattr(spec, name) == value for name, value in CONSERVATIVE_MARKS.items())


def conservative_spec(*, r_encoder: float, r_accel: float | None = None) -> StrutModelSpec:
    """The model to run when no model of the strut is known yet.

    A rigid strut (mode at 1 kHz, damping 0.7: above what a 1 kHz-class
    recording resolves, critically damped) predicts no deflection from the
    encoder's motion, so a wrong mode cannot be imposed on the estimate; the
    accelerometer is de-weighted (variance ``max(1e4 · r_accel, 100)`` (m/s²)²,
    i.e. at least 10 m/s², about 1 g, of std: larger than the motion signals
    of a strut, so its innovations never reach the filter's NIS gate and it
    can only nudge the estimate); the nut
    offset's prior std is one encoder std and the jerk density is high
    (1e4 (m/s³)²/Hz), so the motor side follows the encoder without lag and no
    encoder sample is gated. The estimate is then the encoder's, within its own
    noise, whatever the strut's true mode.

    Parameters
    ----------
    r_encoder
        Encoder variance [m²] (``resolution² / 12``).
    r_accel
        The accelerometer's white-noise variance [(m/s²)²], if known.
    """
    if not (np.isfinite(r_encoder) and r_encoder > 0):
        raise DataError(f"r_encoder: {r_encoder!r}; expected a variance > 0 m²")
    r_acc = CONSERVATIVE_R_ACCEL if r_accel is None else max(1e4 * float(r_accel),
                                                             CONSERVATIVE_R_ACCEL)
    return StrutModelSpec(**CONSERVATIVE_MARKS, nut_std_m=float(np.sqrt(r_encoder)),
                          r_encoder=r_encoder, r_accel=r_acc)



def _checked(t: ArrayLike, encoder_m: ArrayLike, accel_m_s2: ArrayLike
             ) -> tuple[np.ndarray, float, np.ndarray, np.ndarray]:
    t = as_time(t, min_samples=10)
    dt = sample_period(t)
    enc = np.asarray(encoder_m, dtype=float)
    acc = np.asarray(accel_m_s2, dtype=float)
    duration = t[-1] - t[0] + dt
    if duration < MIN_DURATION_S:
        raise DataError(f"t: recording of {duration:.3g} s; expected >= {MIN_DURATION_S} s "
                        "for identification")
    for name, arr in (("encoder_m", enc), ("accel_m_s2", acc)):
        if arr.shape != t.shape:
            raise DataError(f"{name}: shape {arr.shape}; expected {t.shape} like t")
        bad = ~np.isfinite(arr)
        if bad.any():
            k = int(np.argmax(bad))
            raise DataError(f"{name}[{k}]: {arr[k]} ({int(bad.sum())} non-finite samples: "
                            "missing or saturated); expected a complete recording, cut it to "
                            "a stretch without them")
    if np.ptp(acc) == 0.0:
        raise DataError(f"accel_m_s2: constant {acc[0]!r} m/s² over the whole recording; "
                        "expected a live sensor (stuck or saturated?)")
    return t, dt, enc, acc


def _resolution_variance(enc: np.ndarray) -> float:
    steps = np.abs(np.diff(enc))
    steps = steps[steps > 1e-12]
    if steps.size == 0:
        raise DataError("encoder_m: no change over the recording, so its resolution cannot be "
                        "read from it; expected r_encoder to be passed")
    return float(np.min(steps)) ** 2 / 12


def _mean_nis(spec: StrutModelSpec, dt: float, z: np.ndarray, moving: np.ndarray,
              skip: int) -> tuple[float, float]:
    try:
        inn = steady_innovations(spec, dt, z)
    except EstimationError:
        return np.nan, np.nan
    nis = inn.e[:, 1] ** 2 / inn.S[1, 1]
    sel = moving.copy()
    sel[:skip] = False
    return float(np.mean(nis[sel])), float(np.mean(nis[sel] > GATE_NIS))


def _add_unfitted(spec: StrutModelSpec, params: dict[str, ParameterEstimate]) -> None:
    # nut_damping and q_bias are not fitted: the recording cannot separate them
    # from the fitted ones; they are listed so every spec field has an entry.
    for f in fields(StrutModelSpec):
        if f.name not in params:
            params[f.name] = ParameterEstimate(float(getattr(spec, f.name)), np.inf, False,
                                               "not fitted: kept at its start value")


def _not_identified(reason: str, spec: StrutModelSpec, extra: dict[str, ParameterEstimate],
                    frf: FrequencyResponse, dt: float, n: int, nis: float,
                    lead: LeadErrorFit | None = None) -> StrutIdentification:
    params = {k: ParameterEstimate(float(getattr(spec, k)), np.inf, False, reason)
              for k in FITTED}
    params["r_encoder"] = extra.pop("r_encoder")
    params["r_accel"] = ParameterEstimate(spec.r_accel, np.inf, False,
                                          "conservative: accelerometer de-weighted")
    params.update(extra)
    _add_unfitted(spec, params)
    message = (f"not identified: {reason}; running the conservative model (rigid strut, "
               "accelerometer de-weighted), which follows the encoder" + _lead_note(lead))
    return StrutIdentification(spec=spec, parameters=params, excited=False, message=message,
                               frf=frf, nis_before=nis, nis_after=nis, dt=dt, n_samples=n,
                               lead=lead)


def unidentified(reason: str, *, r_encoder: float, dt: float, n_samples: int
                 ) -> StrutIdentification:
    """A strut whose recording cannot be used (``reason``): the conservative model, marked so."""
    spec = conservative_spec(r_encoder=r_encoder)
    empty = np.zeros(0)
    extra = {"r_encoder": ParameterEstimate(r_encoder, 0.0, False, "given"),
             "bias_m_s2": ParameterEstimate(0.0, np.inf, False, reason),
             "scale_factor": ParameterEstimate(1.0, np.inf, False, reason)}
    return _not_identified(reason, spec, extra, FrequencyResponse(empty, empty.astype(complex),
                                                                 empty, empty.astype(complex)),
                           dt, n_samples, np.nan)


def identify_strut(t: ArrayLike, encoder_m: ArrayLike, accel_m_s2: ArrayLike, *,
                   r_encoder: float | None = None,
                   prior: StrutModelSpec | None = None,
                   accel_bandwidth_hz: float = 0.0,
                   accel_bandwidth_order: int = 2,
                   known: StrutModelSpec | None = None,
                   mode_range_hz: tuple[float, float] = DEFAULT_MODE_RANGE_HZ,
                   screw_lead_m: float | None = None,
                   ) -> StrutIdentification:
    """Identify one strut's :class:`StrutModelSpec` from a recording.

    Parameters
    ----------
    t
        ``(N,)`` sample times [s], uniform, at least 1 s, starting with a rest
        of at least 0.2 s (bias and accelerometer noise).
    encoder_m
        ``(N,)`` encoder-derived strut length [m].
    accel_m_s2
        ``(N,)`` accelerometer along the strut [m/s²], gravity and
        centripetal terms already removed by the caller.
    r_encoder
        Encoder variance [m²]; default ``step² / 12`` with the smallest
        encoder step seen in the recording (its count).
    prior
        Start values of the fit and the "before" model of the NIS figures;
        default the conservative spec and start values read off the recording.
    accel_bandwidth_hz, accel_bandwidth_order
        The accelerometer's own response (its data sheet), known, not fitted:
        without it a 300 Hz sensor's phase lag at a 140 Hz mode reads as a
        wrong mode and damping (0: none; ignored with ``prior``, which carries its own).
    known
        A spec whose nut-offset process (``nut_std_m``, ``nut_frequency_hz``,
        ``nut_damping``) is known from the model file and held, not fitted: a
        recording cannot size the slow offset the encoder misses, and a nut
        process fitted freely lets a spurious light mode explain the encoder's
        own wobble.
    mode_range_hz
        ``(low, high)`` where this strut's mode may physically be [Hz] (the
        model file's ``mode_range_hz``); a mode outside it, or at its edge, is
        not identified.
    screw_lead_m
        The screw's lead [m] (the model file's ``screw_lead_m``): its periodic
        lead error, which at speed ``v`` shakes the strut at ``v/lead`` Hz where
        the encoder cannot see it, is learnt first
        (:func:`~estimation.identification.lead_error.fit_lead_error`, checked on
        held-out data) and reported (:attr:`StrutIdentification.lead`); the
        model is identified as without it. None: not looked for.

    The likelihood fit's mode is accepted only when it explains the measured
    frequency response of each half of the recording clearly better than a
    rigid strut (:mod:`~estimation.identification.mode_selection`); otherwise
    the mode the response itself shows, checked the same way, is held and
    the rest fitted; otherwise the strut is not identified, with the reasons.

    Returns
    -------
    StrutIdentification
        ``excited=False`` (and the conservative spec) when the motion does
        not excite the mode.

    Raises
    ------
    DataError
        Shorter than 1 s, non-uniform time, NaN/inf (missing or saturated)
        samples, a constant accelerometer, no rest at the start.
    """
    t, dt, enc, acc = _checked(t, encoder_m, accel_m_s2)
    n = t.size
    r_enc = _resolution_variance(enc) if r_encoder is None else float(r_encoder)
    if not (np.isfinite(r_enc) and r_enc > 0):
        raise DataError(f"r_encoder: {r_encoder!r}; expected a variance > 0 m²")
    rests = detect_rests(t, enc)
    if rests.intervals.shape[0] == 0 or rests.intervals[0, 0] != 0:
        raise DataError("encoder_m: no rest of at least 0.2 s at the start; expected the strut "
                        "to stand still first (bias and accelerometer noise come from it)")
    first = slice(0, int(rests.intervals[0, 1]))
    bias, r_acc, r_acc_std = rest_noise(acc[first])
    extra = {"bias_m_s2": bias,
             "r_encoder": ParameterEstimate(r_enc, 0.0, r_encoder is None,
                                            "from the encoder step" if r_encoder is None
                                            else "given")}
    conservative = conservative_spec(r_encoder=r_enc, r_accel=r_acc)
    before = conservative if prior is None else replace(prior, r_encoder=r_enc)
    lead = None
    if screw_lead_m is not None:
        lead = fit_lead_error(enc, acc - bias.value, dt, screw_lead_m=screw_lead_m,
                              mode_range_hz=mode_range_hz, accel_bandwidth_hz=accel_bandwidth_hz,
                              accel_bandwidth_order=accel_bandwidth_order)
        # Reported, not yet used: correcting the encoder by it (or the accelerometer by its
        # share) changed the fitted motor and mode models for the worse on half of the
        # randomised struts it helped on (docs/identification.md, "Lead error").
    z, moving = _motion_window(enc, acc - bias.value, ~rests.mask, round(WINDOW_PAD_S / dt))
    skip = min(50, z.shape[0] // 10)
    acc_enc = encoder_acceleration(enc, dt)
    freq, H, coh = measure_frf(acc_enc, acc, dt, segment_s=min(1.0, 0.5 * n * dt))
    band = freq <= 0.45 / dt
    freq, H, coh = freq[band], H[band], coh[band]
    nis_before = _mean_nis(before, dt, z, moving, skip)[0] if moving.sum() > skip else np.nan
    travel = float(np.ptp(enc))
    if moving.sum() * dt < 0.2 or travel < 20 * np.sqrt(12 * r_enc):
        extra["scale_factor"] = ParameterEstimate(1.0, np.inf, False, "no motion")
        frf = FrequencyResponse(freq, H, coh, transmissibility(freq, conservative.mode_frequency_hz,
                                                                conservative.mode_damping))
        return _not_identified(f"no motion (travel {travel * 1e6:.3g} um)", conservative, extra,
                               frf, dt, n, nis_before, lead)
    n_clipped = clipped_samples(acc)
    if n_clipped:
        extra["scale_factor"] = ParameterEstimate(1.0, np.inf, False, "accelerometer saturated")
        frf = FrequencyResponse(freq, H, coh, transmissibility(freq, conservative.mode_frequency_hz,
                                                                conservative.mode_damping))
        return _not_identified(f"accelerometer saturated ({n_clipped} samples held at "
                               f"{np.min(acc):.4g} or {np.max(acc):.4g} m/s²)", conservative,
                               extra, frf, dt, n, nis_before, lead)
    bounds = parameter_bounds(dt)
    guess = mode_guess(freq, H, coh, band_hz=(5.0, bounds["mode_frequency_hz"][1]))
    start = replace(before, r_accel=r_acc, r_encoder=r_enc) if prior is not None else replace(
        StrutModelSpec(), **_data_start(acc_enc, dt, r_acc, r_enc),
        accel_bandwidth_hz=accel_bandwidth_hz, accel_bandwidth_order=accel_bandwidth_order)
    held: tuple[str, ...] = ()
    if known is not None:
        start = replace(start, nut_std_m=known.nut_std_m, nut_frequency_hz=known.nut_frequency_hz,
                        nut_damping=known.nut_damping)
        held = ("nut_std_m", "nut_frequency_hz")
    halves = ResponseHalves.measure(acc_enc, acc - bias.value, dt, mode_range_hz=mode_range_hz,
                                    accel_bandwidth_hz=start.accel_bandwidth_hz,
                                    accel_bandwidth_order=start.accel_bandwidth_order)
    range_hz = halves.range_hz

    def fail(reason: str) -> StrutIdentification:
        extra["scale_factor"] = ParameterEstimate(1.0, np.inf, False, "mode not identified")
        frf = FrequencyResponse(freq, H, coh, transmissibility(freq, conservative.mode_frequency_hz,
                                                                conservative.mode_damping))
        return _not_identified(reason, conservative, extra, frf, dt, n, nis_before, lead)

    if not range_hz[0] < range_hz[1]:
        return fail(f"mode range [{range_hz[0]:.3g}, {range_hz[1]:.3g}] Hz is empty at this "
                    "sample rate")
    guess_hz = float(np.clip(guess.frequency_hz, *range_hz))
    try:
        fit = fit_spec(start, dt, z, frequency_guesses=(guess_hz,), skip=skip, known=held,
                       mode_range_hz=range_hz)
    except EstimationError as exc:
        return fail(f"likelihood fit failed ({exc})")
    f_rel = fit.log_std["mode_frequency_hz"]
    f_ml = fit.spec.mode_frequency_hz
    ml_reason = mode_rejection(f_ml, f_ml * float(np.expm1(f_rel)) if np.isfinite(f_rel) else np.inf,
                               halves.misfit(f_ml, fit.spec.mode_damping), range_hz,
                               limit=CONTRADICTION)
    mode_note = "likelihood fit, checked on the held-out frequency response"
    selection = None
    if ml_reason:
        selection = select_mode(halves, candidates_hz=(f_ml,))
        if not selection.accepted:
            return fail(f"likelihood fit rejected: {ml_reason}; frequency response: "
                        f"{selection.reason}")
        held = (*held, "mode_frequency_hz", "mode_damping")
        start = replace(fit.spec, mode_frequency_hz=selection.frequency_hz,
                        mode_damping=selection.damping)
        try:
            fit = fit_spec(start, dt, z, skip=skip, known=held, mode_range_hz=range_hz)
        except EstimationError as exc:
            return fail(f"likelihood fit failed ({exc})")
        f_rel = float(np.log1p(selection.frequency_std / selection.frequency_hz))
        mode_note = f"frequency response (the likelihood fit's {f_ml:.3g} Hz: {ml_reason})"
    spec = _consistent(fit.spec, dt, z, moving, skip)
    rigid = replace(spec, mode_frequency_hz=conservative.mode_frequency_hz,
                    mode_damping=conservative.mode_damping)
    gain = (_log_likelihood(spec, dt, z, skip) - _log_likelihood(rigid, dt, z, skip))
    lo, hi = range_hz
    # A "mode" at the top of the damping range (critically damped) shows no resonance: it fits
    # a slow move's smooth acceleration as well as any (13 Hz, damping 0.7, for a 120 Hz strut).
    resonant = spec.mode_damping < bounds["mode_damping"][1] / 1.02
    excited = bool(gain > MIN_GAIN_PER_SAMPLE * moving.sum() and f_rel < MAX_FREQUENCY_REL_STD
                   and resonant and lo * 1.02 < spec.mode_frequency_hz < hi / 1.02)
    extra["scale_factor"] = scale_factor(acc_enc, acc - bias.value, ~rests.mask, dt,
                                         mode_frequency_hz=spec.mode_frequency_hz)
    # What the accelerometer reads of the fitted mode: through its own response.
    fitted = transmissibility(freq, spec.mode_frequency_hz, spec.mode_damping) * sensor_response(
        freq, spec.accel_bandwidth_hz, spec.accel_bandwidth_order)
    frf = FrequencyResponse(freq, H, coh, fitted)
    if not excited:
        reason = (f"mode not excited (likelihood gain {gain / max(moving.sum(), 1):.3g} nats per "
                  f"moving sample, frequency rel. std {f_rel:.2g}, best {spec.mode_frequency_hz:.3g}"
                  f" Hz{'' if resonant else ', critically damped: no resonance'})")
        return _not_identified(reason, conservative, extra, frf, dt, n, nis_before, lead)
    params: dict[str, ParameterEstimate] = {}
    for k in FITTED:
        value = float(getattr(spec, k))
        if selection is not None and k in ("mode_frequency_hz", "mode_damping"):
            std = selection.frequency_std if k == "mode_frequency_hz" else selection.damping_std
            params[k] = ParameterEstimate(value, std, True, mode_note)
            continue
        if k in held:
            params[k] = ParameterEstimate(value, 0.0, False, "given by the model file")
            continue
        std = value * float(np.expm1(fit.log_std[k])) if np.isfinite(fit.log_std[k]) else np.inf
        at_bound = not (bounds[k][0] * 1.02 < value < bounds[k][1] / 1.02)
        ok = np.isfinite(std) and not at_bound
        note = (mode_note if k == "mode_frequency_hz" else "likelihood fit") + (
            ", at a search bound" if at_bound else "") + (
            "" if np.isfinite(std) else ", flat likelihood") + (
            f", x {value / getattr(fit.spec, k):.3g} for in-motion consistency"
            if value > getattr(fit.spec, k) * 1.001 else "")
        params[k] = ParameterEstimate(value, std, bool(ok), note)
    params["r_encoder"] = extra.pop("r_encoder")
    widened = spec.r_accel / r_acc
    params["r_accel"] = ParameterEstimate(spec.r_accel, r_acc_std * widened, True,
                                          "first-rest variance" + (
                                              f" x {widened:.3g} for in-motion consistency"
                                              if widened > 1.0 else ""))
    params.update(extra)
    _add_unfitted(spec, params)
    nis_after = _mean_nis(spec, dt, z, moving, skip)[0]
    p = params["mode_frequency_hz"]
    zeta = params["mode_damping"]
    message = (f"mode {p.value:.4g} Hz +- {p.std:.2g}, damping {zeta.value:.3g} +- {zeta.std:.2g}"
               f" from {n * dt:.3g} s; accel NIS in motion {nis_before:.3g} -> {nis_after:.3g}"
               f"; FRF coherence at the peak {guess.coherence:.2f}" + _lead_note(lead))
    return StrutIdentification(spec=spec, parameters=params, excited=True, message=message,
                               frf=frf, nis_before=nis_before, nis_after=nis_after, dt=dt,
                               n_samples=n, lead=lead)


def _lead_note(lead: LeadErrorFit | None) -> str:
    """What the message says of the lead error ("" when its screw's lead was not given)."""
    if lead is None:
        return ""
    if not lead.accepted:
        return f"; no lead error learnt ({lead.reason})"
    amps = ", ".join(f"{a * 1e6:.2g}" for a in lead.amplitudes_m)
    return (f"; lead error {amps} um (harmonics 1..{lead.amplitudes_m.size}) seen on held-out "
            "data (reported, not applied)")


def _motion_window(enc: np.ndarray, acc: np.ndarray, moving: np.ndarray, pad: int
                   ) -> tuple[np.ndarray, np.ndarray]:
    """``z = [encoder - encoder[start], accel - bias]`` ``(M, 2)`` and the moving mask ``(M,)``
    over the motion with ``pad`` samples of rest on each side.

    Long rests tell the likelihood little about the mode and cost as much as
    motion; the window starts at rest, where the zero initial state holds.
    """
    idx = np.flatnonzero(moving)
    if idx.size == 0:
        return np.stack([enc - enc[0], acc], axis=-1), moving
    lo, hi = max(int(idx[0]) - pad, 0), min(int(idx[-1]) + 1 + pad, enc.size)
    return np.stack([enc[lo:hi] - enc[lo], acc[lo:hi]], axis=-1), moving[lo:hi]


def _data_start(acc_enc: np.ndarray, dt: float, r_acc: float, r_enc: float) -> dict[str, float]:
    # Start values read off the recording: the jerk density of the encoder's
    # motion, the accelerometer noise as an unmodelled-force density, a nut
    # offset of a few encoder counts; the scan then places the mode.
    jerk = np.diff(acc_enc) / dt
    return {"q_jerk": float(max(np.mean(jerk * jerk) * dt, 1e-2)), "q_mode": r_acc * dt,
            "r_accel": r_acc, "r_encoder": r_enc, "nut_std_m": float(10 * np.sqrt(12 * r_enc)),
            "nut_frequency_hz": 0.1 / dt}


def _log_likelihood(spec: StrutModelSpec, dt: float, z: np.ndarray, skip: int) -> float:
    try:
        return innovation_log_likelihood(spec, dt, z, skip=skip)
    except EstimationError:
        return -np.inf


def _consistent(spec: StrutModelSpec, dt: float, z: np.ndarray, moving: np.ndarray,
                skip: int) -> StrutModelSpec:
    """Widen the accelerometer variance and the jerk density until the model is
    consistent in motion: mean accelerometer NIS at most 1 and, on each channel,
    no more than :data:`GATE_TAIL` of the moving samples beyond the NIS gate.

    The rest variance is the sensor's noise alone; in motion the model's misfit
    adds to it, with heavier tails than a Gaussian. A filter whose gate rejects
    those samples loses the strut and does not recover, so the model is made to
    expect them instead: the accelerometer is trusted less, never more.
    """
    sel = moving.copy()
    sel[:skip] = False
    if not sel.any():
        return spec
    for _ in range(12):
        try:
            inn = steady_innovations(spec, dt, z)
        except EstimationError:
            break
        nis = inn.e[sel] ** 2 / np.diagonal(inn.S)
        tail = np.quantile(nis, 1.0 - GATE_TAIL, axis=0) / GATE_NIS
        widen_acc = max(float(np.mean(nis[:, 1])), float(tail[1]))
        widen_jerk = float(tail[0])
        if widen_acc <= 1.05 and widen_jerk <= 1.05:
            break
        spec = replace(spec, r_accel=spec.r_accel * max(widen_acc, 1.0) ** 2,
                       q_jerk=spec.q_jerk * max(widen_jerk, 1.0) ** 3)
    return spec
