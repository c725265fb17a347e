"""Encoder compensation of the six struts: learn it from a commissioning run, apply it at the edge.

A compensation (:class:`estimation.compensation.EncoderCompensation`, one
per strut) turns each encoder reading into the nut position: backlash and
screw lead error removed, as a CNC's backlash and pitch-error compensation
do. :func:`compensate_recording` applies it to a recording's encoders before
the estimator sees them, so the estimator runs unchanged.

Learning needs a reference: per-strut lengths (laser interferometers along
the struts) or reference TCP poses (a laser tracker), turned into strut
lengths by inverse kinematics. The fit also takes out what the reference
contains but the compensation must not learn: the structural deflection
(about ``-L̈/ω²``, with ``L̈`` the reference's own second derivative) and
thermal growth (linear in the temperature, or in time without one).
:func:`learn_backlash` needs no reference and learns the play only, from the
accelerometers around reversals.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

import numpy as np
from scipy.signal import savgol_filter

from estimation.compensation import (
    EncoderCompensation,
    fit_backlash_from_accelerometer,
    fit_with_reference,
)
from estimation.errors import DataError
from estimation.sensors.encoder import EncoderSpec
from hexapod.io.recording import Recording
from hexapod.model import Hexapod
from kinematics import rt_to_xyzquat, strut_lengths, xyzquat_to_rt

__all__ = ["compensate_recording", "learn_backlash", "learn_compensation", "reference_lengths"]

#: Window of the reference's second derivative (the deflection nuisance) [s]:
#: short against the structural periods that matter (>= 25 ms), long enough to
#: average a laser's resolution.
_DERIVATIVE_WINDOW_S = 0.04


def _six_leads(screw_lead_m: float | Sequence[float] | None) -> tuple[float, ...]:
    if screw_lead_m is None:
        return (EncoderSpec.paper_bed().screw_lead_m,) * 6
    leads = (float(screw_lead_m),) * 6 if np.isscalar(screw_lead_m) else tuple(
        float(v) for v in screw_lead_m)  # type: ignore[union-attr]
    if len(leads) != 6 or not all(np.isfinite(v) and v > 0 for v in leads):
        raise DataError(f"screw_lead_m: {screw_lead_m!r}; expected one lead > 0 m or six")
    return leads


def reference_lengths(recording: Recording, hexapod: Hexapod,
                      reference: np.ndarray | None = None) -> np.ndarray:
    """Reference strut lengths ``(N, 6)`` [m]: given lengths, or IK of ``(N, 7)`` TCP poses.

    ``reference`` ``None`` takes the recording's reference TCP poses.

    Raises
    ------
    DataError
        No reference, a wrong shape, or a NaN/inf (naming the row and column).
    """
    ref = recording.reference if reference is None else np.asarray(reference, dtype=float)
    if ref is None:
        raise DataError(f"{recording.source}: reference: none given and the recording has no "
                        "ref_x..ref_qw columns; expected (N, 6) lengths or (N, 7) TCP poses")
    n = len(recording)
    if ref.ndim != 2 or ref.shape[0] != n or ref.shape[1] not in (6, 7):
        raise DataError(f"{recording.source}: reference: shape {ref.shape}; expected ({n}, 6) "
                        f"strut lengths [m] or ({n}, 7) TCP poses XYZQUAT")
    bad = ~np.isfinite(ref)
    if bad.any():
        row, col = (int(v) for v in np.argwhere(bad)[0])
        raise DataError(f"{recording.source}: reference[{row}, {col}]: {ref[row, col]}; "
                        "expected finite values")
    if ref.shape[1] == 6:
        return ref
    geometry = hexapod.geometry
    R, p = xyzquat_to_rt(ref)
    T_tcp_platform = geometry.T_platform_tcp.inverse()
    platform = rt_to_xyzquat(R @ T_tcp_platform.rotation, p + R @ T_tcp_platform.translation)
    return strut_lengths(geometry.base_anchors, geometry.platform_anchors, platform)


def _nuisance(recording: Recording, lengths: np.ndarray, leg: int) -> np.ndarray:
    window = max(5, 2 * round(_DERIVATIVE_WINDOW_S / recording.dt / 2) + 1)
    if len(recording) < window:
        raise DataError(f"{recording.source}: {len(recording)} samples; expected at least {window} "
                        f"({window * recording.dt:.3g} s) to learn a compensation from")
    accel = savgol_filter(lengths[:, leg], window, 3, deriv=2, delta=recording.dt)
    thermal = recording.t if recording.temperatures is None else recording.temperatures[:, leg]
    columns = np.stack([accel, thermal], axis=1)
    return columns - columns.mean(axis=0)


def learn_compensation(
    recording: Recording,
    hexapod: Hexapod,
    *,
    reference: np.ndarray | None = None,
    screw_lead_m: float | Sequence[float] | None = None,
    harmonics: int = 2,
) -> tuple[EncoderCompensation, ...]:
    """Learn the six struts' compensation from a commissioning run with a reference.

    Parameters
    ----------
    recording
        The run (encoders [m], accelerometers, optional temperatures).
    hexapod
        The machine (for the IK of reference poses).
    reference
        ``(N, 6)`` strut lengths [m] or ``(N, 7)`` TCP poses; default the
        recording's reference poses.
    screw_lead_m
        Lead of each screw [m] (one or six); default the nominal
        :meth:`EncoderSpec.paper_bed` lead of the model file's encoders.
    harmonics
        Periodic lead-error harmonics per strut.

    Returns
    -------
    tuple of EncoderCompensation
        Leg 1..6, each with its parameter stds and ``source``.
    """
    lengths = reference_lengths(recording, hexapod, reference)
    leads = _six_leads(screw_lead_m)
    out = []
    for leg in range(6):
        fit = fit_with_reference(recording.encoders[:, leg], lengths[:, leg],
                                 screw_lead_m=leads[leg], harmonics=harmonics,
                                 nuisance=_nuisance(recording, lengths, leg),
                                 source=recording.source)
        out.append(fit.compensation)
    return tuple(out)


def learn_backlash(recording: Recording, *, screw_lead_m: float | Sequence[float] | None = None,
                   accel_scale: float = 1.0) -> tuple[EncoderCompensation, ...]:
    """Learn the six plays without a reference, from the accelerometers at reversals.

    ``accel_scale`` converts the recording's accelerometer unit to m/s²
    (1 for m/s²). The lead error is left uncompensated (not observable this
    way at machining speeds: see :mod:`estimation.compensation.reversal_fit`).
    """
    leads = _six_leads(screw_lead_m)
    return tuple(
        fit_backlash_from_accelerometer(
            recording.t, recording.encoders[:, leg], accel_scale * recording.accels[:, leg],
            screw_lead_m=leads[leg], source=recording.source).compensation
        for leg in range(6))


def remaining_nut_std(compensations: Sequence[EncoderCompensation]) -> float:
    """What a compensation leaves of the nut's offset from the motor side, as a std [m].

    The largest of the six struts' fit residual RMS and play uncertainty,
    combined: the size of the estimator's nut process
    (``[estimator] nut_std_m``) once the encoders are compensated.
    """
    return float(max(np.hypot(c.residual_rms_m, c.backlash_std_m) for c in compensations))


def compensate_recording(recording: Recording, compensations: Sequence[EncoderCompensation], *,
                         initial_direction: int | Sequence[int | None] | None = None
                         ) -> Recording:
    """Return ``recording`` with each encoder replaced by its compensated reading [m].

    ``initial_direction``: from which side each play is engaged at the first
    sample (+1: after an outward move; see
    :func:`estimation.compensation.play_operator`); ``None`` assumes the
    direction of each strut's first motion.
    """
    if len(compensations) != 6 or not all(isinstance(c, EncoderCompensation)
                                          for c in compensations):
        raise DataError(f"compensations: {len(compensations)} items; expected six "
                        "EncoderCompensation (leg 1..6)")
    starts = (initial_direction,) * 6 if initial_direction is None or np.isscalar(
        initial_direction) else tuple(initial_direction)  # type: ignore[arg-type]
    encoders = np.stack([c.apply(recording.encoders[:, leg], initial_direction=starts[leg])
                         for leg, c in enumerate(compensations)], axis=1)
    return replace(recording, encoders=encoders)
