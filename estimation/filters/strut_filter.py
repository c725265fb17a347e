"""One strut's filter: a step-by-step wrapper and a whole-recording fusion.

:class:`StrutFilter` holds only the current :class:`FilterState` and orders
the calls of the pure functions in :mod:`estimation.filters.kalman`.
:func:`fuse_strut` runs the project's model over a recording (encoder +
accelerometer), with the checks, gating and flags a user needs.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view
from numpy.typing import ArrayLike

from estimation.consistency.gate import FUSION_GATE_PROBABILITY, NisGate
from estimation.consistency.guard import GuardSpec, guard_departure
from estimation.consistency.monitor import MonitorSpec, monitor_init, monitor_step
from estimation.correction.rests import detect_rests
from estimation.correction.temperature import compensate_temperature
from estimation.errors import DataError
from estimation.faults.detect import detect_faults
from estimation.faults.encoder_steps import encoder_step_spans
from estimation.faults.spec import ACCEL_FAULTS, FaultSpec, SensorFault
from estimation.filters.kalman import FilterRun, innovation, predict, update
from estimation.filters.models import StateSpaceModel, StrutModelSpec, strut_model
from estimation.filters.smoother import rts_smooth
from estimation.sensors.accelerometer import (
    AccelerometerSpec,
    check_accelerometer_units,
    detect_saturation,
)
from estimation.sensors.encoder import EncoderSpec
from estimation.sensors.validation import as_time, sample_period

__all__ = ["FLAGS", "FilterState", "FusedStrut", "StepResult", "StrutFilter", "fuse_strut",
           "guard_fused"]

#: Bits of the per-sample ``flags`` of :class:`FusedStrut`. Each
#: :class:`~estimation.faults.SensorFault` ``f`` is the bit ``f << 5``
#: (``accel_stuck`` ... ``accel_delay``); ``model_mismatch``: the consistency
#: monitor de-weights the accelerometer and the output leans toward the
#: encoder; ``encoder_gate_overridden``: the gate would have rejected the
#: encoder again during a mismatch and was overruled.
FLAGS = {"encoder_missing": 1, "encoder_gated": 2, "accel_missing": 4,
         "accel_saturated": 8, "accel_gated": 16,
         **{f"{kind.name.lower()}": int(kind) << 5 for kind in SensorFault},
         "model_mismatch": 1 << (5 + len(SensorFault)),
         "encoder_gate_overridden": 1 << (6 + len(SensorFault)),
         "guarded": 1 << (7 + len(SensorFault))}


#: The monitor :func:`fuse_strut` runs unless told otherwise (frozen, shared).
DEFAULT_MONITOR = MonitorSpec()


@dataclass(frozen=True)
class FilterState:
    """Prior at sample ``k``: state ``x`` ``(n,)`` and covariance ``P`` ``(n, n)``."""

    x: np.ndarray
    P: np.ndarray
    k: int = 0


@dataclass(frozen=True)
class StepResult:
    """One step: posterior ``x``, ``P``; innovation ``y`` ``(m,)``, ``S``; per-channel
    ``nis`` ``(m,)``; ``used`` and ``gated`` channel masks ``(m,)``."""

    x: np.ndarray
    P: np.ndarray
    y: np.ndarray
    S: np.ndarray
    nis: np.ndarray
    used: np.ndarray
    gated: np.ndarray


class StrutFilter:
    """Step-by-step Kalman filter over a :class:`StateSpaceModel`.

    Parameters
    ----------
    model
        The model (matrices are not copied: they are read-only).
    x0, P0
        Prior at the first sample.
    gate
        Optional :class:`~estimation.consistency.NisGate` (``dof=1``) applied
        to each channel's normalised innovation.
    """

    def __init__(self, model: StateSpaceModel, x0: ArrayLike, P0: ArrayLike, *,
                 gate: NisGate | None = None) -> None:
        x0 = np.asarray(x0, dtype=float)
        P0 = np.asarray(P0, dtype=float)
        n = model.dim_x
        if x0.shape != (n,) or P0.shape != (n, n):
            raise DataError(f"x0, P0: shapes {x0.shape}, {P0.shape}; expected ({n},), ({n}, {n})")
        if gate is not None and gate.dof != 1:
            raise DataError(f"gate.dof: {gate.dof}; expected 1 (one channel at a time)")
        self._model = model
        self._gate = gate
        self._state = FilterState(x0.copy(), P0.copy(), 0)

    @property
    def state(self) -> FilterState:
        """The current prior (a frozen snapshot)."""
        return self._state

    def step(self, z: ArrayLike) -> StepResult:
        """Update with ``z`` ``(m,)`` (NaN = missing channel), then predict to the next sample."""
        m = self._model
        z = np.asarray(z, dtype=float).reshape(m.dim_z)
        x, P = self._state.x, self._state.P
        finite = np.isfinite(z)
        y, S = innovation(x, P, np.where(finite, z, 0.0), m.H, m.R)
        nis = y * y / np.diagonal(S)
        gated = finite & (nis > (np.inf if self._gate is None else self._gate.threshold))
        use = finite & ~gated
        x_post, P_post, y, S = update(x, P, z, m.H, m.R, use=use)
        x_next, P_next = predict(x_post, P_post, m.F, m.Q)
        self._state = FilterState(x_next, P_next, self._state.k + 1)
        return StepResult(x_post, P_post, y, S, nis, use, gated)


@dataclass(frozen=True)
class FusedStrut:
    """Fused strut-end estimate, all ``(N,)``.

    Attributes
    ----------
    t
        Sample times [s].
    position, velocity, acceleration
        Strut-end estimates [m, m/s, m/s²].
    position_std, velocity_std
        Their standard deviations [m, m/s].
    nis
        Normalised innovation squared of the encoder channel (χ², 1 dof).
    flags
        Bit mask per sample, see :data:`FLAGS`.
    n_gated
        Number of gated (rejected) measurements.
    """

    t: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    position_std: np.ndarray
    velocity_std: np.ndarray
    nis: np.ndarray
    flags: np.ndarray
    n_gated: int


def _first_rest_mean(t: np.ndarray, encoder: np.ndarray, accel: np.ndarray) -> float:
    # Missing encoder samples hold the last reading, for rest detection only.
    idx = np.maximum.accumulate(np.where(np.isfinite(encoder), np.arange(encoder.size), 0))
    rests = detect_rests(t, encoder[idx])
    if rests.intervals.shape[0] == 0 or rests.intervals[0, 0] != 0:
        raise DataError("encoder: no rest of at least 0.2 s at the start; expected the strut "
                        "to stand still first (recording too short for bias estimation?)")
    window = accel[: rests.intervals[0, 1]]
    window = window[np.isfinite(window)]
    if window.size < 10:
        raise DataError(f"accel: {window.size} finite samples in the first rest; expected >= 10 "
                        "for the bias estimate")
    return float(np.mean(window))


@dataclass(frozen=True)
class _MonitoredRun:
    run: FilterRun
    r_accel_factor: np.ndarray
    overridden: np.ndarray


def _run_monitored(model: StateSpaceModel, z: np.ndarray, x0: np.ndarray, P0: np.ndarray,
                   gate: float, monitor: MonitorSpec | None) -> _MonitoredRun:
    """The gated filter, sample by sample, with the consistency monitor in the loop.

    The monitor judges each innovation against the nominal ``R``; the update
    then uses the accelerometer variance times the monitor's factor, and the
    encoder gate is overruled when the monitor says so.
    """
    N, (m, n) = z.shape[0], model.H.shape
    H, F, Q, R0 = model.H, model.F, model.Q, model.R
    state = None if monitor is None else monitor_init(monitor, model.dt)
    x, P = x0.copy(), P0.copy()
    out = {"x_prior": np.empty((N, n)), "P_prior": np.empty((N, n, n)), "x": np.empty((N, n)),
           "P": np.empty((N, n, n)), "y": np.empty((N, m)), "S": np.empty((N, m, m)),
           "used": np.empty((N, m), bool), "gated": np.empty((N, m), bool),
           "nis_channel": np.empty((N, m))}
    factor, overridden = np.ones(N), np.zeros(N, bool)
    finite = np.isfinite(z)
    zf = np.where(finite, z, 0.0)
    for k in range(N):
        out["x_prior"][k], out["P_prior"][k] = x, P
        y, S = innovation(x, P, zf[k], H, R0)
        s_nom = np.diagonal(S)
        nis_nom = y * y / s_nom
        R = R0
        if state is not None:
            state, _, f, no_gate = monitor_step(
                monitor, state, np.where(finite[k], nis_nom, np.nan), y, s_nom,
                encoder_gate_wanted=bool(finite[k, 0] and nis_nom[0] > gate))
            factor[k], overridden[k] = float(f), bool(no_gate)
            if factor[k] > 1.0:
                R = R0.copy()
                R[1, 1] *= factor[k]
        nis_k = y * y / (s_nom + np.diagonal(R - R0))
        gated = finite[k] & (nis_k > gate)
        gated[0] &= not overridden[k]
        use = finite[k] & ~gated
        x, P, y, S = update(x, P, zf[k], H, R, use=None if use.all() else use)
        out["x"][k], out["P"][k], out["y"][k], out["S"][k] = x, P, y, S
        out["used"][k], out["gated"][k], out["nis_channel"][k] = use, gated, nis_nom
        if k + 1 < N:
            x, P = predict(x, P, F, Q)
    return _MonitoredRun(FilterRun(**out), factor, overridden)


def fuse_strut(t: ArrayLike, encoder_m: ArrayLike, accel_m_s2: ArrayLike, *,
               spec: StrutModelSpec | None = None,
               accelerometer: AccelerometerSpec | None = None,
               temperature_c: ArrayLike | None = None,
               gate_probability: float | None = FUSION_GATE_PROBABILITY, smooth: bool = False,
               bias_std_m_s2: float = 0.01, encoder: EncoderSpec | None = None,
               faults: FaultSpec | None = None,
               monitor: MonitorSpec | None = DEFAULT_MONITOR) -> FusedStrut:
    """Fuse one strut's encoder and accelerometer into its strut-end motion.

    Parameters
    ----------
    t
        ``(N,)`` sample times [s], uniform and strictly increasing.
    encoder_m, accel_m_s2
        ``(N,)`` encoder [m] and accelerometer [m/s²]; NaN marks a missing
        sample, which is skipped and flagged.
    spec
        Filter tuning (default :class:`StrutModelSpec`).
    accelerometer
        Sensor spec: enables the unit check (volts read as m/s²), saturation
        flags, the fault detectors (:func:`~estimation.faults.detect_faults`)
        and, with ``temperature_c`` ``(N,)`` [°C], temperature compensation.
    gate_probability
        NIS gate per channel (None: no gate; default the fusion gate,
        :data:`~estimation.consistency.gate.FUSION_GATE_PROBABILITY`); rejected samples are flagged.
    smooth
        Rauch–Tung–Striebel smoothing (offline) instead of the causal filter.
    bias_std_m_s2
        Prior std of the bias left after the first-rest mean is removed.
    encoder
        Encoder spec for the fault detectors' count allowances (optional).
    faults
        Fault detector settings (default :class:`~estimation.faults.FaultSpec`).
        The recording is judged as a whole (the offline bits: each fault
        from the start of its evidence window); while an accelerometer fault
        lasts the accelerometer is left out (the encoder kept), and an
        encoder jump leaves that encoder sample out. Each is flagged.
    monitor
        Model-consistency monitor (None: off). While it reports a mismatch,
        the accelerometer variance is multiplied by its factor ``f``, the
        outputs move toward the encoder (position: its reading; velocity and
        acceleration: the filter's motor side) by ``1 - 1/f`` of the model's
        correction, whose discarded part is added to the position variance,
        and the samples are flagged ``model_mismatch``.
        The output does so from ``monitor.window_s`` before the monitor's
        decision (the evidence it waited for); the filter's own
        de-weighting stays causal.

    Raises
    ------
    DataError
        Bad time base (non-increasing, gap), wrong shapes, accelerometer in
        volts, no rest at the start (too short to estimate the bias).
    """
    t = as_time(t, min_samples=10)
    dt = sample_period(t)
    enc = np.asarray(encoder_m, dtype=float)
    acc = np.asarray(accel_m_s2, dtype=float)
    for name, arr in (("encoder", enc), ("accel", acc)):
        if arr.shape != t.shape:
            raise DataError(f"{name}: shape {arr.shape}; expected {t.shape} like t")
        if np.isinf(arr).any():
            k = int(np.argmax(np.isinf(arr)))
            raise DataError(f"{name}[{k}]: {arr[k]} sample; expected finite or NaN (missing)")
    if not np.isfinite(enc[0]):
        raise DataError("encoder[0]: NaN sample; expected the first encoder reading")
    flags = np.zeros(t.shape, dtype=np.int64)
    flags[~np.isfinite(enc)] |= FLAGS["encoder_missing"]
    flags[~np.isfinite(acc)] |= FLAGS["accel_missing"]
    if accelerometer is not None:
        finite = np.isfinite(acc)
        check_accelerometer_units(acc[finite], accelerometer)
        saturated = np.zeros(t.shape, dtype=bool)
        saturated[finite] = detect_saturation(acc[finite], accelerometer)
        flags[saturated] |= FLAGS["accel_saturated"]
        fault_bits = detect_faults(t, enc, acc, accelerometer=accelerometer, encoder=encoder,
                                   spec=faults).offline_bits
        # From a jump of the count until it is undone, the reading is in doubt.
        jumps = (fault_bits & int(SensorFault.ENCODER_JUMP | SensorFault.ENCODER_SLIP)) != 0
        jumps |= encoder_step_spans(enc, jumps, accelerations=np.where(
            (fault_bits & int(ACCEL_FAULTS)) != 0, np.nan, acc), dt=dt)
        fault_bits = np.where(jumps, fault_bits | int(SensorFault.ENCODER_JUMP), fault_bits)
        flags |= fault_bits << 5
        acc = np.where(saturated | ((fault_bits & int(ACCEL_FAULTS)) != 0), np.nan, acc)
        enc = np.where(jumps, np.nan, enc)
        if temperature_c is not None:
            acc = compensate_temperature(np.where(np.isfinite(acc), acc, 0.0), temperature_c,
                                         accelerometer) + np.where(np.isfinite(acc), 0.0, np.nan)
    spec = StrutModelSpec() if spec is None else spec
    model = strut_model(spec, dt)
    try:
        bias0 = _first_rest_mean(t, enc, acc)
    except DataError:
        if accelerometer is None:
            raise
        # A recording without a usable first rest keeps its error; one whose accelerometer
        # the detectors left out over the whole first rest cannot be zeroed: the accelerometer
        # is left out of the run (flagged missing) and the strut follows its encoder.
        _first_rest_mean(t, enc, np.asarray(accel_m_s2, dtype=float))
        flags[np.isfinite(acc)] |= FLAGS["accel_missing"]
        acc, bias0 = np.full_like(acc, np.nan), 0.0
        # Nothing checks a mode then: its deflection would be the model's word alone, so the
        # strut runs rigid (its mode above what the sample rate resolves).
        spec = replace(spec, mode_frequency_hz=max(spec.mode_frequency_hz, 0.45 / dt),
                       mode_damping=max(spec.mode_damping, 0.7))
        model = strut_model(spec, dt)
    x0 = np.zeros(model.dim_x)
    names = model.state_names
    x0[names.index("x_m")], x0[names.index("b_a")] = enc[0], bias0
    # A strut at rest with a well-known start: the deflection, nut offset,
    # motion and the sensor's response start near zero; the bias keeps its
    # first-rest uncertainty.
    P0 = np.diag([spec.r_encoder, 1e-8, 1e-4, spec.nut_std_m**2 + 1e-14, 1e-6, 1e-12, 1e-8,
                  bias_std_m_s2**2, *([1e-8] * (model.dim_x - 8))])
    gate = np.inf if gate_probability is None else NisGate(1, probability=gate_probability).threshold
    mon = _run_monitored(model, np.stack([enc, acc], axis=-1), x0, P0, gate, monitor)
    run = mon.run
    flags[run.gated[:, 0]] |= FLAGS["encoder_gated"]
    flags[run.gated[:, 1]] |= FLAGS["accel_gated"]
    flags[mon.overridden] |= FLAGS["encoder_gate_overridden"]
    x, P = rts_smooth(model, run) if smooth else (run.x, run.P)
    C = model.C
    out = x @ C.T
    var = np.einsum("ij,...jk,ik->...i", C, P, C)
    # Toward the encoder: keep 1/f of the model's correction to the motor side.
    # The recording is judged as a whole, so the output leans toward the
    # encoder from the start of the window that raised the mismatch.
    keep = 1.0 / mon.r_accel_factor
    if monitor is not None:
        n_back = round(monitor.window_s / dt)
        keep = np.min(sliding_window_view(np.concatenate([keep, np.full(n_back, keep[-1])]),
                                          n_back + 1), axis=-1)
    # The anchor is the encoder reading itself (the filter's motor side where it is
    # missing): when the encoder channel is what the model cannot explain, the
    # filter's motor-side state is no better than the rest of it.
    anchor = x[:, :3].copy()
    anchor[:, 0] = np.where(np.isfinite(enc), enc, anchor[:, 0])
    discarded = (1.0 - keep) * (out[:, 0] - anchor[:, 0])
    out = anchor + keep[:, None] * (out - anchor)
    flags[keep < 1.0] |= FLAGS["model_mismatch"]
    return FusedStrut(t=t, position=out[:, 0], velocity=out[:, 1], acceleration=out[:, 2],
                      position_std=np.sqrt(var[:, 0] + discarded**2),
                      velocity_std=np.sqrt(var[:, 1]),
                      nis=run.nis_channel[:, 0], flags=flags, n_gated=int(run.gated.sum()))


def guard_fused(fused: FusedStrut, encoder_m: ArrayLike, accel_m_s2: ArrayLike,
                spec: GuardSpec) -> FusedStrut:
    """``fused`` with its departure from the encoder held to what the strut's physics allows.

    :func:`~estimation.consistency.guard.guard_departure` on ``position -
    encoder``, with the accelerometer ``(N,)`` [m/s²] less its first-rest mean
    (its bias and gravity) as the strut end's acceleration. Rows where the
    guard acts are flagged ``guarded`` and ``model_mismatch``; their position
    variance grows by the square of what the guard removed (no jump at the bound).
    Velocity and acceleration are the filter's.
    """
    enc = np.asarray(encoder_m, dtype=float)
    acc = np.asarray(accel_m_s2, dtype=float)
    dt = float(np.median(np.diff(fused.t)))
    strut_end = acc - _first_rest_mean(fused.t, enc, acc)
    # A missing or rejected encoder reading is no reference to hold the estimate to.
    distrusted = (fused.flags & (FLAGS["encoder_missing"] | FLAGS["encoder_gated"])) != 0
    result = guard_departure(np.where(distrusted, np.nan, fused.position - enc), strut_end, dt,
                             spec)
    on = result.active
    if not on.any():
        return fused
    flags = fused.flags.copy()
    flags[on] |= FLAGS["guarded"] | FLAGS["model_mismatch"]
    position = np.where(on, enc + result.departure, fused.position)
    excess = np.where(on, np.abs(fused.position - enc) - result.bound, 0.0)
    std = np.sqrt(fused.position_std**2 + excess**2)
    return replace(fused, position=position, position_std=std, flags=flags)
