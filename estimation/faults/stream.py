"""Streaming fault detection: the decisions of :func:`detect_faults`, one sample at a time.

:class:`FaultMonitor` keeps only an explicit frozen :class:`FaultMonitorState`
(the trailing windows, the low-pass filter states and the held decisions)
and applies the same rules as the batch form, so its bits at sample ``k``
equal ``detect_faults(...).bits[..., k]`` (the causal bits; the batch
``offline_bits`` also move each onset back by its evidence window).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import ArrayLike
from scipy import signal

from estimation.errors import DataError
from estimation.faults.detect import (
    NEVER,
    WINDOW_KINDS,
    bits_of,
    dead_value,
    decide,
    latch_rows,
    lowpass_sos,
    lowpass_zi,
)
from estimation.faults.encoder_tests import slip_mask
from estimation.faults.spec import FaultSpec, fault_thresholds
from estimation.sensors.accelerometer import AccelerometerSpec
from estimation.sensors.encoder import EncoderSpec

__all__ = ["FaultMonitor", "FaultMonitorState"]


@dataclass(frozen=True, eq=False)
class FaultMonitorState:
    """Everything the streaming detector carries from one sample to the next.

    Attributes
    ----------
    k
        Samples seen.
    t_last
        Time of the last sample [s].
    windows
        Trailing windows ``(..., W)`` of held accelerometer, dropout mask,
        low-passed accelerometer, low-passed encoder Δ², held encoder and its
        ``|Δ³x|`` (the stream takes its samples at their nominal instants).
    dead_run
        Length ``(...)`` of the current run of exact zeros or rail values.
    enc_prev
        The two previous held encoder readings ``(..., 2)`` [m].
    zi_accel, zi_encoder
        Low-pass states ``(sections, ..., 2)``.
    held
        Latched window decisions ``(..., 8)`` (int8 0/1, :data:`WINDOW_KINDS`).
    last_bad
        The last sample ``(...)`` with an accelerometer fault (for the stuck test).
    """

    k: int
    t_last: float
    windows: tuple[np.ndarray, ...]
    dead_run: np.ndarray
    enc_prev: np.ndarray
    acc_prev: np.ndarray
    zi_accel: np.ndarray
    zi_encoder: np.ndarray
    held: np.ndarray
    last_bad: np.ndarray


class FaultMonitor:
    """Per-sample fault bits of one strut or a batch ``(...)`` of struts.

    Parameters
    ----------
    accelerometer, encoder, spec
        As for :func:`~estimation.faults.detect_faults`.
    dt
        Sample period [s].
    """

    def __init__(self, accelerometer: AccelerometerSpec, *, dt: float,
                 encoder: EncoderSpec | None = None, spec: FaultSpec | None = None) -> None:
        self._thr = fault_thresholds(FaultSpec() if spec is None else spec, accelerometer, dt,
                                     encoder)
        self._sos = lowpass_sos(self._thr)
        self._state: FaultMonitorState | None = None

    @property
    def state(self) -> FaultMonitorState | None:
        """The current state (None before the first sample)."""
        return self._state

    def _start(self, t: float, enc: np.ndarray, acc: np.ndarray, drop: np.ndarray
               ) -> FaultMonitorState:
        W, shape = self._thr.n_window, acc.shape
        acc_h = np.where(drop, 0.0, acc)
        enc_h = np.where(np.isfinite(enc), enc, 0.0)
        windows = (np.repeat(acc_h[..., None], W, -1), np.ones((*shape, W), dtype=bool),
                   np.zeros((*shape, W)), np.zeros((*shape, W)), np.repeat(enc_h[..., None], W, -1),
                   np.zeros((*shape, W)))
        n_sec = self._sos.shape[0]
        return FaultMonitorState(k=0, t_last=t - self._thr.dt, windows=windows,
                                 dead_run=np.zeros(shape, dtype=np.int64),
                                 enc_prev=np.stack([enc_h, enc_h], -1), acc_prev=acc_h,
                                 zi_accel=lowpass_zi(self._sos, acc_h),
                                 zi_encoder=np.zeros((n_sec, *shape, 2)),
                                 held=np.zeros((*shape, len(WINDOW_KINDS)), dtype=np.int8),
                                 last_bad=np.full(shape, NEVER, dtype=np.int64))

    def update(self, t: float, encoder_m: ArrayLike, accel_m_s2: ArrayLike) -> np.ndarray:
        """Take sample ``t`` [s] (encoder [m], accelerometer [m/s²], each ``(...)``); return its bits.

        Raises
        ------
        DataError
            ``t`` not one sample period after the previous sample, or shapes
            that change between calls.
        """
        thr = self._thr
        enc = np.asarray(encoder_m, dtype=float)
        acc = np.asarray(accel_m_s2, dtype=float)
        if enc.shape != acc.shape:
            raise DataError(f"encoder_m, accel_m_s2: shapes {enc.shape}, {acc.shape}; expected equal")
        dead = dead_value(acc, thr)
        s = self._start(float(t), enc, acc, ~np.isfinite(acc) | dead) if self._state is None \
            else self._state
        if s.windows[0].shape[:-1] != acc.shape:
            raise DataError(f"accel_m_s2: shape {acc.shape}; expected {s.windows[0].shape[:-1]} "
                            "as in the first call")
        if abs(float(t) - s.t_last - thr.dt) > 0.01 * thr.dt:
            raise DataError(f"t: {float(t)!r} s after {s.t_last!r} s; expected one sample "
                            f"period {thr.dt!r} s later (no gaps)")
        dead_run = np.where(dead, s.dead_run + 1, 0)
        drop = ~np.isfinite(acc) | (dead_run >= thr.n_dropout)
        acc_h = np.where(~np.isfinite(acc) | dead, s.acc_prev, acc)
        enc_h = np.where(np.isfinite(enc), enc, s.enc_prev[..., 1])
        if s.k >= 2:
            d2 = (enc_h - 2 * s.enc_prev[..., 1] + s.enc_prev[..., 0]) / (thr.dt * thr.dt)
        else:
            d2 = np.zeros_like(enc_h)
        a_in = s.acc_prev if s.k >= 1 else acc_h
        jump = np.abs(d2) > thr.jump_m / (thr.dt * thr.dt)
        # The slip test on the windows' last samples: the batch's third difference and the
        # accelerometer's largest change over the same four samples.
        w_acc, w_enc = s.windows[0], s.windows[4]
        if s.k >= 3:
            excess = np.abs(enc_h - 3 * w_enc[..., -1] + 3 * w_enc[..., -2] - w_enc[..., -3])
        else:
            excess = np.zeros_like(enc_h)
        change = np.maximum(np.abs(acc_h - w_acc[..., -1]) if s.k >= 1 else 0.0,
                            np.maximum(np.abs(w_acc[..., -1] - w_acc[..., -2]) if s.k >= 2
                                       else 0.0,
                                       np.abs(w_acc[..., -2] - w_acc[..., -3]) if s.k >= 3
                                       else 0.0))
        slip = slip_mask(excess, change, thr)
        e_lp, zi_e = signal.sosfilt(self._sos, np.where(jump | slip, 0.0, d2)[..., None],
                                    axis=-1, zi=s.zi_encoder)
        a_lp, zi_a = signal.sosfilt(self._sos, a_in[..., None], axis=-1, zi=s.zi_accel)
        new = (acc_h, drop, a_lp[..., 0], e_lp[..., 0], enc_h, excess)
        windows = tuple(np.concatenate([w[..., 1:], x[..., None]], axis=-1)
                        for w, x in zip(s.windows, new, strict=True))
        if s.k % thr.n_decide == 0:
            dec = decide(thr, *windows)[..., None, :]
        else:
            dec = np.full((*s.held.shape[:-1], 1, s.held.shape[-1]), -1, dtype=np.int8)
        held, last_bad = latch_rows(thr, dec, s.held, drop[..., None], np.array([s.k]),
                                    s.last_bad)
        held = held[..., 0, :]
        self._state = replace(s, k=s.k + 1, t_last=float(t), windows=windows, dead_run=dead_run,
                              enc_prev=np.stack([s.enc_prev[..., 1], enc_h], -1), acc_prev=acc_h,
                              zi_accel=zi_a, zi_encoder=zi_e, held=held.astype(np.int8),
                              last_bad=last_bad)
        return bits_of(drop, jump, slip, held)
