"""The causal pass over a whole recording: the edge at once, the common case in the compiled scan.

:meth:`PoseEstimator.step` checks and converts one sample, steps the filters
and builds a :class:`~hexapod.pipeline.results.PoseEstimate`: right for a
stream, but for a recording most of that is per-sample Python around a few µs
of arithmetic. Here the same pass is split:

1. :func:`hexapod.pipeline.edge.recording_samples` checks and converts every sample at once, with
   the flags :meth:`PoseEstimator.sample` would raise (units, saturation, time
   steps, gaps, warm-up, faults found by the pre-pass);
2. runs of samples in the common case (filters started, no restart, every
   accelerometer usable, no model mismatch, one step length) go through
   :class:`~hexapod.pipeline.kernels.scan.CompiledScan`, which stops at the
   first sample the compiled step declines; that sample, and every other, takes
   :meth:`PoseEstimator.filter_sample` (the numpy step, the monitor) exactly as
   a stream would;
3. the consistency monitor judges the scanned samples at its own period; when
   a judgement finds a mismatch, the scan is re-run up to that sample and the
   stream goes on from there.

The numbers are those of the streaming loop (a test holds them within 1e-9):
the scan runs the streaming step's own compiled function on the same state.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from hexapod.io.results import PoseFlag
from hexapod.pipeline.bank import held_covariance_model
from hexapod.pipeline.edge import RecordingSamples
from hexapod.pipeline.kernels.context import NEAR_SINGULAR_CONDITION
from hexapod.pipeline.results import strut_flags
from hexapod.pipeline.state import EstimatorState

if TYPE_CHECKING:
    from hexapod.pipeline.streaming import StreamingEstimator

#: Samples per call of the scan: large enough that the call's cost vanishes,
#: small enough that its rows stay in cache.
SCAN_CHUNK = 512

#: A full filter's covariance is held (and the constant-gain step run) once the
#: part of it still to move, extrapolated from its change over the last two
#: scans of one step model (a geometric convergence), is below this relative to
#: the diagonal's scales: the held covariance then gives the streaming loop's
#: numbers within about that. A change below :data:`HOLD_FLOOR` (the
#: round-off a converged recursion keeps making) holds it at once.
HOLD_TOLERANCE = 1e-11
HOLD_FLOOR = 1e-14


class CovarianceHistory:
    """The filters' covariances of a pass, each distinct one stored once.

    ``index`` ``(N,)`` maps a sample to its row of the ``P_prior`` and ``P``
    tables ``(R, 6, n, n)``: where the pass held its covariance, every sample
    of the stretch shares one row (an hour at 1 kHz would otherwise be 38 GB).
    The tables grow by doubling; rows are written into them once.
    """

    def __init__(self, n: int, m: int) -> None:
        self.index = np.zeros(n, dtype=np.int64)
        self.rows = 0
        capacity = max(1, min(n, 65536))
        self._P_prior, self._P = np.empty((2, capacity, 6, m, m))

    def reserve(self, k: int) -> tuple[np.ndarray, np.ndarray]:
        """The next ``k`` rows of ``(P_prior, P)`` to write into (appended by :meth:`commit`)."""
        first = self.rows
        if first + k > len(self._P):
            capacity = max(2 * len(self._P), first + k)
            for name in ("_P_prior", "_P"):
                grown = np.empty((capacity, *self._P.shape[1:]))
                grown[:first] = getattr(self, name)[:first]
                setattr(self, name, grown)
        return self._P_prior[first:first + k], self._P[first:first + k]

    def commit(self, k: int) -> int:
        """Append the ``k`` rows written into :meth:`reserve`'s; return the first one's index."""
        first = self.rows
        self.rows += k
        return first

    def add(self, P_prior: np.ndarray, P: np.ndarray) -> int:
        """Append rows ``(k, 6, n, n)``; return the first one's index."""
        dst_prior, dst = self.reserve(len(P))
        dst_prior[...], dst[...] = P_prior, P
        return self.commit(len(P))

    def tables(self) -> tuple[np.ndarray, np.ndarray]:
        """``(P_prior, P)`` ``(R, 6, n, n)`` (views)."""
        return self._P_prior[:self.rows], self._P[:self.rows]


@dataclass
class CausalArrays:
    """What the causal pass writes per sample; the history only for the smoother.

    ``history``: ``x_prior`` and ``x`` ``(N, 6, n)``, ``F_index`` ``(N,)``,
    ``breaks`` ``(N, 6)``; ``covariances`` the :class:`CovarianceHistory`.
    """

    platform: np.ndarray
    covariances: np.ndarray
    lengths: np.ndarray
    variances: np.ndarray
    nis: np.ndarray
    flags: np.ndarray
    history: dict[str, np.ndarray] | None = None
    covariance_history: CovarianceHistory | None = None

    @classmethod
    def empty(cls, n: int, m: int, history: bool) -> CausalArrays:
        """Arrays for ``n`` samples of filters with ``m`` states."""
        hist = cov = None
        if history:
            hist = {"x_prior": np.empty((n, 6, m)), "x": np.empty((n, 6, m)),
                    "breaks": np.zeros((n, 6), dtype=bool), "F_index": np.zeros(n, np.int64)}
            cov = CovarianceHistory(n, m)
        return cls(np.empty((n, 7)), np.empty((n, 6, 6)), np.empty((n, 6)), np.empty((n, 6)),
                   np.empty((n, 6)), np.zeros(n, dtype=np.int64), hist, cov)


class _ModelTable:
    """The distinct step models of a pass, numbered for the smoother's transition table."""

    def __init__(self) -> None:
        self.index: dict[int, int] = {}
        self.F: list[np.ndarray] = []

    def number(self, model: object) -> int:
        key = id(model)
        if key not in self.index:
            self.index[key] = len(self.F)
            self.F.append(model.F)  # type: ignore[attr-defined]
        return self.index[key]


def _next_true(mask: np.ndarray, *, strict: bool = False) -> np.ndarray:
    """``(N,)`` index of the first True of ``mask`` at or after (``strict``: after) each sample
    (``N`` where none)."""
    n = len(mask)
    idx = np.append(np.flatnonzero(mask), n)
    return idx[np.searchsorted(idx, np.arange(n) + (1 if strict else 0))]


def _normalised_change(P_old: np.ndarray, P_new: np.ndarray) -> float:
    """Largest change of the covariances ``(6, n, n)`` relative to their diagonals' scales."""
    d = 1.0 / np.sqrt(np.diagonal(P_new, axis1=-2, axis2=-1))
    return float(np.max(np.abs(P_new - P_old) * d[:, :, None] * d[:, None, :]))


@dataclass
class _Held:
    """A converged covariance held for one step model, and the model that runs it."""

    model: object
    epoch: int
    steady: object
    #: Its row in the history's covariances (-1: not stored yet).
    row: int = -1
    history: object = None


class _CausalPass:
    """One causal pass: the arrays it fills, the scans it uses, the covariance it may hold."""

    def __init__(self, estimator: StreamingEstimator, samples: RecordingSamples, history: bool) -> None:
        self.estimator, self.samples, self.history = estimator, samples, history
        n = len(samples.t)
        self.out = CausalArrays.empty(0, estimator.context.n, history)
        self.base = 0
        self.table = _ModelTable()
        self.scan = estimator.batch_scan(history=history)
        full = estimator.settings.filter_mode == "full"
        self.held_scan = estimator.batch_scan(history=history, mode="steady") \
            if full and self.scan is not None else None
        self.held: _Held | None = None
        #: (model, epoch, change) of the last whole scan that ran the full covariance.
        self.last_change: tuple[object, int, float] | None = None
        self.rows = {id(scan): np.empty((SCAN_CHUNK, scan.width))
                     for scan in (self.scan, self.held_scan) if scan is not None}
        self.readings = np.empty((SCAN_CHUNK, 18))
        self._empty = np.empty(0)
        # Where the scan may not run: a restart or an unusable accelerometer.
        blocked = samples.restart | ~samples.accel_ok.all(axis=1)
        self.blocked = blocked
        self.next_blocked = _next_true(blocked)
        # The end of each run of one step length (a sample whose step differs from the last's).
        changed = np.zeros(n, dtype=bool)
        changed[2:] = np.diff(samples.step_keys[1:]) != 0
        self.next_change = _next_true(changed, strict=True)

    def run(self, start: int, stop: int, on_first: object = None, bar: object = None
            ) -> CausalArrays:
        """Samples ``start:stop`` (after those before them), into fresh arrays of that size."""
        estimator = self.estimator
        self.out = CausalArrays.empty(stop - start, estimator.context.n, self.history)
        self.base = start
        k = start
        while k < stop:
            state = estimator.state
            taken = 0
            if self.scan is not None and state.started and not self.blocked[k] \
                    and not state.mismatch_any:
                end = min(k + SCAN_CHUNK, int(self.next_blocked[k]), int(self.next_change[k]),
                          stop)
                taken = self._scan_run(k, end)
            if taken == 0:
                self._numpy_sample(k)
                taken = 1
                if k == 0 and on_first is not None:
                    on_first()  # type: ignore[operator]
            k += taken
            if bar is not None:
                bar.update(taken)  # type: ignore[attr-defined]
        return self.out

    def _numpy_sample(self, k: int) -> None:
        estimator, out = self.estimator, self.out
        self.held = None  # the numpy step may move the covariance
        sample = self.samples.sample(k)
        est = estimator.filter_sample(sample)
        state = estimator.state
        i = k - self.base
        out.platform[i] = state.pose
        out.covariances[i] = est.covariance
        out.lengths[i] = est.lengths
        out.variances[i] = np.diagonal(est.length_covariance)
        out.nis[i] = est.nis
        out.flags[i] = est.flags
        if out.history is not None:
            h = out.history
            h["x_prior"][i], h["x"][i] = state.x_prior, state.x
            out.covariance_history.index[i] = out.covariance_history.add(  # type: ignore[union-attr]
                state.P_prior[None], state.P[None])
            h["F_index"][i] = self.table.number(state.model)
            h["breaks"][i] = (state.rejections > 0) | state.restarted | ~sample.accel_ok

    def _scan_run(self, k: int, end: int) -> int:
        """Scan samples ``k:end`` (one step length); return how many were taken (0: none)."""
        estimator, samples = self.estimator, self.samples
        context, state = estimator.context, estimator.state
        model = context.model(samples.t[k] - state.t)
        held = self.held
        if held is not None and (held.model is not model or held.epoch != state.epoch):
            held = self.held = None
        scan = self.scan if held is None else self.held_scan
        assert scan is not None
        kernel = scan.kernel
        if not kernel.load(context, state, model if held is None else held.steady):
            return 0
        kernel.load_state(state)
        count = end - k
        readings, rows = self.readings, self.rows[id(scan)]
        readings[:count, 0:6] = samples.encoders[k:end]
        readings[:count, 6:12] = samples.accels[k:end]
        readings[:count, 12:18] = samples.accels[k:end]
        start_state = kernel.u[:kernel.layout.n_state].copy()
        history = self._history_views(k, count, held is not None)
        taken = scan(readings[:count], rows, history)
        if taken == 0:
            return 0
        fields = scan.fields
        state.model = model
        state.mark_common_case()
        mismatch_at = self._judge(state, rows, fields, taken)
        # The kernel's output buffer holds the last sample's outputs only if the scan ran to the end.
        last_outputs = taken == count
        if 0 <= mismatch_at < taken - 1:
            # Go on from the judged sample: re-run the scan up to it (the same numbers).
            kernel.u[:kernel.layout.n_state] = start_state
            taken = scan(readings[:mismatch_at + 1], rows, history)
            assert taken == mismatch_at + 1
            last_outputs = True
        self._store(k, taken, rows, fields, model, mismatch_at >= 0)
        a, b = fields["y"]
        state.innovations = rows[taken - 1, a:b].reshape(6, 2).copy()
        a, b = fields["S_diag"]
        state.innovation_variances = rows[taken - 1, a:b].reshape(6, 2).copy()
        # (the constant-gain kernel has no P⁻ output: the held one stays the state's)
        kernel.store_state(state, priors=last_outputs)
        state.t = float(samples.t[k + taken - 1])
        state.k += taken
        if held is None and self.held_scan is not None and taken == SCAN_CHUNK \
                and mismatch_at < 0:
            self._maybe_hold(model, start_state, kernel)
        return taken

    def _judge(self, state: EstimatorState, rows: np.ndarray,
               fields: dict[str, tuple[int, int]], taken: int) -> int:
        """The monitor's judgements within a scan, as the stream would make them: the row of
        the first that raised a mismatch (-1: none)."""
        monitor = self.estimator.monitor
        if state.monitor is None:
            return -1
        # rows j with (state.k + j + 1) % every == 0
        first = (-(state.k + 1)) % monitor.every
        judged = np.arange(first, taken, monitor.every)
        a, b = fields["y"]
        c, d = fields["S_diag"]
        stop = monitor.judge_run(state, rows[judged, a:b].reshape(-1, 6, 2),
                                 rows[judged, c:d].reshape(-1, 6, 2))
        return int(judged[stop]) if stop < len(judged) else -1

    def _store(self, k: int, taken: int, rows: np.ndarray, fields: dict[str, tuple[int, int]],
               model: object, mismatch: bool) -> None:
        out, r = self.out, rows[:taken]
        flags = self.samples.flags[k:k + taken] | np.where(
            r[:, fields["kappa"][0]] > NEAR_SINGULAR_CONDITION, int(PoseFlag.NEAR_SINGULAR), 0)
        k, stop = k - self.base, k - self.base + taken
        state = self.estimator.state
        a, b = fields["pose"]
        out.platform[k:stop] = r[:, a:b]
        a, b = fields["cov"]
        out.covariances[k:stop] = r[:, a:b].reshape(taken, 6, 6)
        a, b = fields["lengths"]
        out.lengths[k:stop] = r[:, a:b]
        a, b = fields["length_cov"]
        out.variances[k:stop] = r[:, a:b].reshape(taken, 6, 6).diagonal(axis1=1, axis2=2)
        a, b = fields["nis"]
        out.nis[k:stop] = r[:, a:b]
        if mismatch:
            flags[-1] |= strut_flags(state.mismatch, PoseFlag.MODEL_MISMATCH)
        out.flags[k:stop] = flags
        if out.history is None:
            return
        # (the scan wrote the states, and the covariances into the reserved rows, itself)
        h = out.history
        cov = out.covariance_history
        assert cov is not None
        if self.held is None:
            first = cov.commit(taken)
            cov.index[k:stop] = np.arange(first, first + taken)
        else:
            if self.held.row < 0 or self.held.history is not cov:
                self.held.row, self.held.history = cov.add(state.P_prior[None], state.P[None]), cov
            cov.index[k:stop] = self.held.row
        h["F_index"][k:stop] = self.table.number(model)

    def _history_views(self, k: int, count: int, held: bool) -> tuple[np.ndarray, ...]:
        """Where the scan of samples ``k:k+count`` writes the history: ``x⁻``, ``P⁻``, ``x``, ``P``."""
        out = self.out
        if out.history is None:
            return ()
        i = k - self.base
        if held:  # the constant-gain step has no covariance outputs
            P_prior = P = self._empty
        else:
            P_prior, P = out.covariance_history.reserve(count)  # type: ignore[union-attr]
        return (out.history["x_prior"][i:i + count], P_prior, out.history["x"][i:i + count], P)

    def _maybe_hold(self, model: object, start_state: np.ndarray, kernel: object) -> None:
        """Hold the covariance once what it has still to move is below :data:`HOLD_TOLERANCE`."""
        state = self.estimator.state
        a, b = kernel.layout.inputs["P"]  # type: ignore[attr-defined]
        change = _normalised_change(start_state[a:b].reshape(state.P.shape), state.P)
        last = self.last_change
        self.last_change = (model, state.epoch, change)
        if change >= HOLD_FLOOR:
            if last is None or last[0] is not model or last[1] != state.epoch:
                return
            ratio = change / max(last[2], 1e-300)
            if not (ratio < 0.99 and change * ratio / (1.0 - ratio) < HOLD_TOLERANCE):
                return
        self.held = _Held(model, state.epoch, held_covariance_model(
            model, state.P_prior, state.P))  # type: ignore[arg-type]


def causal_pass(estimator: StreamingEstimator, samples: RecordingSamples, *, history: bool = False,
                on_first: object = None, bar: object = None) -> tuple[CausalArrays, np.ndarray]:
    """Run the estimator over every sample (state reset first): the arrays and the F table.

    ``on_first``: called with no argument after the first sample (the unit
    check needs the start's state). ``bar``: a tqdm bar to advance.
    """
    estimator.reset()
    run = _CausalPass(estimator, samples, history)
    out = run.run(0, len(samples.t), on_first, bar)
    m = estimator.context.n
    F = np.stack(run.table.F) if run.table.F else np.empty((0, 6, m, m))
    return out, F


def causal_chunks(estimator: StreamingEstimator, samples: RecordingSamples, chunk: int, *,
                  on_first: object = None, bar: object = None) -> Iterator[tuple[int, CausalArrays]]:
    """:func:`causal_pass` (no history) ``chunk`` samples at a time: ``(start, arrays)`` pairs.

    The same numbers as one pass (the state runs on between chunks); only a
    chunk's arrays are held at a time.
    """
    estimator.reset()
    run = _CausalPass(estimator, samples, history=False)
    n = len(samples.t)
    for start in range(0, n, chunk):
        yield start, run.run(start, min(n, start + chunk), on_first if start == 0 else None, bar)


__all__ = ["HOLD_FLOOR", "HOLD_TOLERANCE", "SCAN_CHUNK", "CausalArrays", "CovarianceHistory",
           "causal_chunks",
           "causal_pass"]
