"""The TCP pose estimator: a description, a state and a kernel.

:class:`PoseEstimator` holds the machine and its
:class:`~hexapod.pipeline.settings.EstimatorSettings` (frozen), one
:class:`~hexapod.pipeline.state.EstimatorState` (everything that changes per
sample) and the two kernels of :mod:`hexapod.pipeline.kernels`: the compiled
step takes the common case, the numpy step every other. :meth:`~PoseEstimator.step`
checks and converts one sample at the edge (SI units, saturation, time step)
and streams; :meth:`~PoseEstimator.run` scans a recording
(:mod:`hexapod.pipeline.batch`), identifying the struts' models on it first
when none was given.
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Iterator

import numpy as np

from estimation.errors import ConfigError, DataError
from hexapod.config import Config, load_config
from hexapod.edge_rules import classify_steps
from hexapod.edge_rules.units import accelerations_si
from hexapod.encoder_corrections import EncoderCorrections
from hexapod.io.recording import Recording
from hexapod.io.results import PoseFlag
from hexapod.model import Hexapod
from hexapod.pipeline.batch import run_recording, run_recording_chunks
from hexapod.pipeline.guard import StrutGuards
from hexapod.pipeline.identify import MachineIdentification, settings_with_model
from hexapod.pipeline.kernels.compiled_step import (
    CompiledStep,
    build_compiled_step,
    compiled_readings,
    compiled_step,
)
from hexapod.pipeline.kernels.context import Sample, StepContext
from hexapod.pipeline.kernels.numpy_step import numpy_step
from hexapod.pipeline.kernels.scan import CompiledScan
from hexapod.pipeline.monitor import ModelMonitor
from hexapod.pipeline.prepass import Prepass
from hexapod.pipeline.results import EstimatedTrajectory, PoseEstimate
from hexapod.pipeline.settings import EstimatorSettings
from hexapod.pipeline.state import EstimatorState
from kinematics.forward import ForwardSolver

_SIX = (6,)
_FLOAT = np.dtype(np.float64)
_TIMES = (float, np.float64)


def _vector(name: str, value: object, unit: str) -> np.ndarray:
    if np.iscomplexobj(value):  # float() of a complex drops its imaginary part, with a warning
        raise DataError(f"{name}: {value!r}; expected (6,) real numbers in {unit}")
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise DataError(f"{name}: {value!r}; expected (6,) numbers in {unit}") from None
    if array.shape != (6,):
        raise DataError(f"{name}: shape {array.shape}; expected (6,) {unit}")
    if not np.isfinite(array).all():
        i = int(np.flatnonzero(~np.isfinite(array))[0])
        raise DataError(f"{name}[{i}] (leg {i + 1}): {array[i]} sample; expected finite {unit}")
    return array


def _flag(name: str, value: object) -> None:
    """A switch must be a bool: ``smooth='no'`` is truthy and would run smoothed."""
    if not isinstance(value, (bool, np.bool_)):
        raise ConfigError(f"{name}: {value!r}; expected True or False")


class PoseEstimator:
    """Streaming and batch TCP pose estimation from six encoders and six accelerometers.

    Parameters
    ----------
    hexapod
        The machine (geometry and Pinocchio model).
    settings
        Strut models, sensors, gates: an :class:`EstimatorSettings` or a model
        file's :class:`hexapod.config.Config`; default ``EstimatorSettings()``
        (the shipped file: the conservative strut model).
    model
        The struts' identified models: a
        :class:`~hexapod.pipeline.identify.MachineIdentification`, or a model
        file (path or ``Config``) whose ``[estimator]`` table holds them.
        Without one, :meth:`step` runs the conservative model (rows flagged
        ``NO_MODEL``, a warning once) and :meth:`run` identifies the struts on
        the recording first.
    dt
        Nominal sample period [s] (default 1 ms); every step is discretised
        with its own length; :meth:`run` uses the recording's median period.
    solver
        A :class:`kinematics.forward.ForwardSolver` to reuse (building one
        compiles code); by default one is built on ``hexapod.model``.
    compiled_step
        Run the common case of :meth:`step` as one compiled function (same
        numbers, several times faster) when a C compiler is available.
    corrections
        What the encoder columns are and their compensation and offsets
        (:class:`hexapod.encoder_corrections.EncoderCorrections`), applied to
        every sample first; default: those of the model file ``settings`` or
        ``model`` is (a ``Config`` or a path), else none.
    """

    def __init__(
        self,
        hexapod: Hexapod,
        settings: EstimatorSettings | Config | None = None,
        *,
        model: MachineIdentification | Config | str | os.PathLike[str] | None = None,
        dt: float = 1e-3,
        solver: ForwardSolver | None = None,
        compiled_step: bool = True,
        corrections: EncoderCorrections | None = None,
    ) -> None:
        if not isinstance(hexapod, Hexapod):
            raise ConfigError(f"hexapod: {hexapod!r}; expected a hexapod.Hexapod "
                              "(Hexapod.default(), Hexapod.from_urdf(path))")
        self.hexapod = hexapod
        self.compiled_step = bool(compiled_step)
        if isinstance(model, (str, os.PathLike)):
            model = load_config(model)
        if corrections is None:
            source = settings if isinstance(settings, Config) else model
            corrections = EncoderCorrections.from_config(source) if isinstance(source, Config) \
                else EncoderCorrections.none()
        elif not isinstance(corrections, EncoderCorrections):
            raise ConfigError(f"corrections: {corrections!r}; expected EncoderCorrections or None")
        #: Applied to the encoder readings of every sample first.
        self.corrections = corrections
        self._correct = corrections.active
        if settings is None:
            settings = EstimatorSettings()
        elif not isinstance(settings, EstimatorSettings):
            if not isinstance(settings, Config):
                raise ConfigError(f"settings: {settings!r}; expected EstimatorSettings, a Config "
                                  "(hexapod.config.load_config) or None")
            settings = EstimatorSettings.from_config(settings)
        if solver is not None and not isinstance(solver, ForwardSolver):
            raise ConfigError(f"solver: {solver!r}; expected a kinematics.ForwardSolver or None")
        self.solver = solver if solver is not None else ForwardSolver.from_model(
            hexapod.model, home=hexapod.geometry.home_pose)
        self.settings: EstimatorSettings = settings
        #: The identification the estimator runs on (None: given as settings, or none).
        self.identification: MachineIdentification | None = None
        #: The identification the last :meth:`run` ran on (found on its recording, or given).
        self.last_identification: MachineIdentification | None = None
        self._warned = False
        self.set_dt(dt)
        if model is not None:
            self.set_model(model)

    # ------------------------------------------------------------------ set-up
    def set_dt(self, dt: float) -> None:
        """Set the nominal sample period ``dt`` [s] and reset."""
        if not (isinstance(dt, (int, float)) and np.isfinite(dt) and dt > 0):
            raise DataError(f"dt: {dt!r} s; expected a finite period > 0")
        self.dt = float(dt)
        self._build()

    def set_model(self, model: MachineIdentification | Config | str | os.PathLike[str]) -> None:
        """Run the struts' identified models from now on (the state is kept: a stream goes on)."""
        state = getattr(self, "state", None)
        self.settings = settings_with_model(self.settings, model)
        self.identification = model if isinstance(model, MachineIdentification) else None
        self._build(keep=state)

    def _build(self, keep: EstimatorState | None = None) -> None:
        self.context = StepContext.build(self.hexapod, self.settings, self.solver, self.dt)
        # The compiled step: built at the first step that could use it; False
        # when unavailable or not wanted.
        self._kernel: CompiledStep | bool | None = None if self.compiled_step else False
        self._scans: dict[tuple[bool, str | None], CompiledScan | None] = {}
        self._fast: CompiledStep | None = None
        # The time base's rules, and the longest step that does not restart the filters [s].
        self._rules = self.settings.time_rules
        self._gap = self._rules.longest_step(self.dt)
        # NO_MODEL and the bits of the struts that run the conservative model, on every row.
        self._no_model = self.settings.no_model_flags
        self.monitor = ModelMonitor(self.settings, self.dt)
        self.guards = StrutGuards(self.hexapod.geometry, self.settings, self.dt)
        if keep is None:
            self.reset()

    def reset(self) -> None:
        """Forget the state: the next :meth:`step` starts the filters afresh."""
        self.state = EstimatorState(self.context.n)
        self.monitor.reset(self.state)
        self.guards.reset()

    # ------------------------------------------------------------------ the edge
    def accelerations(self, accels: np.ndarray, temperatures: np.ndarray | None
                      ) -> tuple[np.ndarray, np.ndarray]:
        """Readings ``(..., 6)`` in m/s², temperature-compensated, and the saturation mask.

        See :func:`hexapod.edge_rules.units.accelerations_si`.
        """
        return accelerations_si(self.settings, self.context.accel_range, accels, temperatures,
                                same=self.context.same_accelerometers)

    def sample(self, t: float, encoders: object, accels: object,
               temperatures: object | None = None, *, corrected: bool = False) -> Sample:
        """Check and convert one sample at the edge; the flags it raises before any filtering.

        The encoders are converted and compensated by :attr:`corrections`
        unless ``corrected`` (a recording corrected as a whole already).

        Raises
        ------
        DataError
            A non-finite time or reading (naming the leg), a wrong shape, or a
            time not after the last sample's.
        """
        if isinstance(t, bool) or not isinstance(t, (int, float, np.floating, np.integer)) \
                or not np.isfinite(t):
            raise DataError(f"t: {t!r}; expected a finite time in s")
        t = float(t)
        enc = _vector("encoders", encoders, "m")
        nut = None
        if not corrected and self._correct:
            nut, enc = self.corrections.step(self.state.encoder_nut, enc)
        acc_raw = _vector("accels", accels, self.settings.accel_units)
        temps = None if temperatures is None else _vector("temperatures", temperatures, "degC")
        acc, saturated = self.accelerations(acc_raw, temps)
        restart, flags = self._time_flags(t)
        return Sample(t, enc, acc, ~saturated, saturated, restart, flags, nut)

    def _time_flags(self, t: float) -> tuple[bool, int]:
        """``(restart, flags)`` of a sample at ``t`` [s] after the last: gap, irregular step
        (:func:`hexapod.edge_rules.classify_steps`, as the reader and the batch pass judge
        them), warm-up, no model.

        Raises
        ------
        DataError
            ``t`` not after the last sample's.
        """
        state, settings = self.state, self.settings
        flags = self._no_model
        restart = not state.started
        if state.started:
            refused, gap, irregular = classify_steps(t - state.t, self.dt, self._rules)
            if refused:
                raise DataError(f"t: {t!r} s after {state.t!r} s; expected a time after the "
                                "last sample's (strictly increasing)")
            restart = bool(gap)
            if irregular:
                flags |= PoseFlag.TIME_IRREGULAR
        t0 = t if not state.started else state.t0
        if t - t0 < settings.warmup_s:
            flags |= PoseFlag.WARMUP
        return restart, flags

    # ------------------------------------------------------------------ streaming
    def step(
        self,
        t: float,
        encoders: np.ndarray,
        accels: np.ndarray,
        temperatures: np.ndarray | None = None,
    ) -> PoseEstimate:
        """Fuse one sample of the six struts and return the TCP pose estimate.

        Parameters
        ----------
        t
            Sample time [s], after the last sample's. A step longer than
            ``settings.max_gap_factor`` periods restarts the filters (flagged).
        encoders
            ``(6,)`` encoder strut lengths [m].
        accels
            ``(6,)`` accelerometer readings in ``settings.accel_units``.
        temperatures
            ``(6,)`` sensor temperatures [°C], optional.

        Raises
        ------
        DataError
            A non-finite time or reading (naming the leg), a wrong shape, or a
            time not after the last one. The state is unchanged then.
        """
        fast = self._fast
        state = self.state
        if fast is not None and temperatures is None and state.k > 0 and not state.mismatch_any \
                and type(encoders) is np.ndarray and type(accels) is np.ndarray \
                and encoders.shape == _SIX and accels.shape == _SIX \
                and encoders.dtype == _FLOAT and accels.dtype == _FLOAT \
                and type(t) in _TIMES and 0.0 < t - state.t <= self._gap:
            # The common case of a float64 stream in m/s²: straight into the compiled
            # step, which checks the readings itself (finite, within range); where
            # it declines, the checked path below takes the sample afresh.
            out = compiled_readings(fast, self.context, state, t, encoders, accels,
                                    self._time_flags(t)[1])
            if out is not None:
                self.state, estimate = out
                return self.guards.step(self.monitor.observe(self.state, estimate), encoders,
                                        accels, self.solver)
        sample = self.sample(t, encoders, accels, temperatures)
        if not self.settings.identified and not self._warned:
            self._warned = True
            warnings.warn("PoseEstimator: no identified strut model; running the conservative "
                          "model (about encoder-only, rows flagged NO_MODEL) until one is given "
                          "(PoseEstimator(..., model=...) or set_model)", UserWarning, stacklevel=2)
        return self.step_sample(sample)

    def step_sample(self, sample: Sample) -> PoseEstimate:
        """Fuse one checked :class:`Sample` (from :meth:`sample`), guarded."""
        estimate = self.filter_sample(sample)
        accels = np.where(sample.saturated, np.nan, sample.accels)
        return self.guards.step(estimate, sample.encoders, accels, self.solver)

    def filter_sample(self, sample: Sample) -> PoseEstimate:
        """The filters' and the monitor's estimate of one checked :class:`Sample`, before the
        guard (the batch pass guards a whole run at once)."""
        out = None
        if self._kernel is not False and self.state.started:
            kernel = self._compiled_kernel()
            if kernel is not None:
                out = compiled_step(kernel, self.context, self.state, sample)
        if out is None:
            out = numpy_step(self.context, self.state, sample)
        self.state, estimate = out
        if sample.nut is not None:
            self.state.encoder_nut = sample.nut
        return self.monitor.observe(self.state, estimate)

    def _compiled_kernel(self) -> CompiledStep | None:
        """The compiled step (built at the first call that could use it), or None."""
        if self._kernel is None:
            self._kernel = build_compiled_step(self.context) or False
            # The fast path of step(): readings already in SI units, nothing to correct.
            if self._kernel and self.settings.accel_units == "m/s2" and not self._correct \
                    and self.settings.identified:
                self._fast = self._kernel
        return self._kernel or None

    # ------------------------------------------------------------------ batch
    def batch_scan(self, *, history: bool = False, mode: str | None = None
                   ) -> CompiledScan | None:
        """The compiled scan :meth:`run` uses, or None.

        None without the compiled step (``compiled_step=False``, no C
        compiler, a model it is not built for). ``history``: the scan keeps the
        filters' priors and posteriors of every sample (for the smoother).
        ``mode="steady"`` for a full filter: the scan of the constant-gain
        step, which runs it where its covariance has converged.
        """
        key = (history, mode)
        if key not in self._scans:
            kernel = self._compiled_kernel() if self.compiled_step else None
            if kernel is not None and mode is not None and mode != kernel.mode:
                kernel = build_compiled_step(self.context, mode)
            scan = None if kernel is None else CompiledScan(kernel, self.solver.anchors,
                                                             history=history)
            self._scans[key] = scan if scan is not None and scan.available else None
        return self._scans[key]

    def run(self, recording: Recording, *, smooth: bool = False, progress: bool = False,
            identify: bool | None = None) -> EstimatedTrajectory:
        """Estimate every sample of ``recording`` (causal; RTS-smoothed with ``smooth``).

        The pass runs on a working copy of this estimator (:meth:`_for_run`), with
        the recording's median step as its period and a fresh state: this
        estimator's settings, period and streaming state are left as they were, so
        two runs of two recordings are two independent estimates. ``identify``
        (default: when no model was given) identifies each strut's model on the
        recording itself first; :attr:`last_identification` holds the model the
        run ran on. With ``progress`` a tqdm bar is shown.
        """
        _flag("smooth", smooth)
        _flag("progress", progress)
        if identify is not None:
            _flag("identify", identify)
        work = self._for_run()
        causal, smoothed = run_recording(work, recording, smooth=smooth, progress=progress,
                                         identify=identify)
        self.last_identification = work.identification
        return smoothed if smoothed is not None else causal

    def run_chunks(self, recording: Recording, chunk: int = 65536, *, progress: bool = False,
                   identify: bool | None = None, before: Prepass | None = None
                   ) -> Iterator[EstimatedTrajectory]:
        """:meth:`run` (causal) in pieces of ``chunk`` samples, for outputs too long to hold.

        The pieces carry the same numbers as one :meth:`run`; each is an
        :class:`EstimatedTrajectory` of its samples only (its ``faults`` the
        report's window), so a caller writing them out holds one piece at a
        time (:func:`hexapod.pipeline.results.write_trajectory_chunks`). ``before``: the
        recording's pre-pass when the caller has it (:func:`hexapod.pipeline.prepass.prepass`).
        """
        work = self._for_run()

        def pieces() -> Iterator[EstimatedTrajectory]:
            for piece in run_recording_chunks(work, recording, chunk, progress=progress,
                                              identify=identify, before=before):
                self.last_identification = work.identification
                yield piece

        return pieces()

    def _for_run(self) -> PoseEstimator:
        """A working copy for one batch pass, which sets its model and period and resets its
        state: the machine, solver, settings and corrections shared, nothing of this one changed."""
        work = PoseEstimator(self.hexapod, self.settings, solver=self.solver,
                             compiled_step=self.compiled_step, corrections=self.corrections)
        work.identification = self.identification
        return work


__all__ = ["PoseEstimator"]
