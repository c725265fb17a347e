"""The estimator's common step through the compiled function of :mod:`~.step_function`.

:func:`compiled_step` has the signature of
:func:`~hexapod.pipeline.kernels.numpy_step.numpy_step` and the same numbers
(a test holds them equal). It takes only the common case: a started filter,
every accelerometer usable, no model mismatch, and — decided inside the compiled function —
every channel within its gate, the lengths in the stroke and FK converged.
Otherwise it returns None *without touching the state*, and the numpy step
takes the sample. The state goes into the function's input buffer and comes
back from its output buffer after every step it takes (one copy); the
state's arrays are then views of the function's input buffer, so the next
compiled step need not copy them in, and a rejected call (which writes only
the output buffer) leaves them untouched.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pinocchio as pin

from hexapod.io.results import PoseFlag
from hexapod.pipeline.bank import BankModel
from hexapod.pipeline.kernels.context import NEAR_SINGULAR_CONDITION, Sample, StepContext
from hexapod.pipeline.kernels.step_function import (
    N_CHANNELS,
    StepPattern,
    compiled_step_function,
    step_layout,
)
from hexapod.pipeline.results import PoseEstimate
from hexapod.pipeline.state import EstimatorState

#: A second step length, relative to the nominal one, whose models' non-zeros
#: make the :class:`StepPattern` with the nominal ones.
PATTERN_PROBE_FACTOR = 1.37

#: ``nis_dof`` of a step that used both channels of every strut (shared, read-only).
_BOTH_CHANNELS = np.full(6, N_CHANNELS, dtype=np.int64)
_BOTH_CHANNELS.setflags(write=False)


class CompiledStep:
    """Buffers and calls of one compiled step function: scratch memory, one per estimator.

    The input vector ``u`` and output vector ``y`` are fixed numpy arrays wired
    to the function through CasADi's buffer interface (an ordinary CasADi call
    costs ~20 µs of conversions). The model's matrices, gates and limits are
    written into ``u`` only when the step's model, the start or the
    accelerometer weights change.

    Parameters
    ----------
    function
        From :func:`~hexapod.pipeline.kernels.step_function.compiled_step_function`.
    mode, n, pattern
        Filter mode, number of filter states and structural zeros it was built for.
    """

    def __init__(self, function: ca.Function, mode: str, n: int, pattern: StepPattern) -> None:
        self.mode = mode
        self.n = n
        self.pattern = pattern
        self.layout = step_layout(mode, n)
        self.u = np.zeros(self.layout.n_in)
        self.y = np.zeros(self.layout.n_out)
        P_shape = (6, n, n) if mode == "full" else (0,)
        self._buf, self._eval = function.buffer()
        self._buf.set_arg(0, memoryview(self.u))
        self._buf.set_res(0, memoryview(self.y))
        self._x, self._P, self._pose, self._J_inv = (self.input(k) for k in ("x", "P", "pose", "J_inv"))
        n_state = self.layout.n_state
        self._u_state, self._y_state = self.u[:n_state], self.y[:n_state]
        #: The input state as the state's arrays: after a step the state *is* these
        #: views, so the next call need not copy it in (a rejected call writes only ``y``).
        self.state_views = (self._x.reshape(6, n), self._P.reshape(P_shape if mode == "full"
                                                                    else (0,)),
                            self._pose, self._J_inv.reshape(6, 6))
        self.enc, self.acc, self.acc_raw = (self.input(k) for k in ("enc", "acc", "acc_raw"))
        self._ok = self.layout.outputs["ok"][0]
        #: Views of the outputs: x⁻, x, P⁻, P, L, L̇, Σ_L, NIS, Σ_tcp, pose, J⁻¹, κ_F.
        self.outputs = tuple(self.output(k).reshape(shape) for k, shape in (
            ("x_prior", (6, n)), ("x", (6, n)), ("P_prior", P_shape), ("P", P_shape),
            ("lengths", (6,)), ("rates", (6,)), ("length_cov", (6, 6)), ("nis", (6,)),
            ("cov", (6, 6)), ("pose", (7,)), ("J_inv", (6, 6)), ("kappa", (1,))))
        #: Views of the innovations ``(6, 2)`` and their variances ``(6, 2)``.
        self.innovations = (self.output("y").reshape(6, N_CHANNELS),
                            self.output("S_diag").reshape(6, N_CHANNELS))
        self.kappa = self.output("kappa")
        #: The contiguous outputs an estimate keeps: lengths, rates, Σ_L, NIS, Σ_tcp.
        start, stop = self.layout.outputs["lengths"][0], self.layout.outputs["cov"][1]
        assert [self.layout.outputs[k][0] - start for k in
                ("lengths", "rates", "length_cov", "nis", "cov")] == [0, 6, 12, 48, 54]
        self.block = slice(start, stop)
        self._loaded: tuple[int, BankModel, bytes, np.ndarray] | None = None
        self._covered: set[BankModel] = set()

    def input(self, key: str) -> np.ndarray:
        """The view of ``u`` holding input field ``key``."""
        a, b = self.layout.inputs[key]
        return self.u[a:b]

    @staticmethod
    def estimate_views(block: np.ndarray) -> tuple[np.ndarray, ...]:
        """Lengths, rates, ``Σ_L`` ``(6, 6)``, NIS and ``Σ_tcp`` ``(6, 6)`` as views of ``block``."""
        return (block[0:6], block[6:12], block[12:48].reshape(6, 6), block[48:54],
                block[54:90].reshape(6, 6))

    def output(self, key: str) -> np.ndarray:
        """The view of ``y`` holding output field ``key``."""
        a, b = self.layout.outputs[key]
        return self.y[a:b]

    def load(self, context: StepContext, state: EstimatorState, model: BankModel) -> bool:
        """Write the parameters of ``model`` and ``state``'s start and weights, if they changed.

        False (nothing written) when ``model`` has a non-zero where the
        function was built with a structural zero.
        """
        loaded = self._loaded
        factor = state.r_accel_factor
        if loaded is not None and loaded[1] is model and loaded[0] == state.epoch and (
                loaded[3] is factor or loaded[2] == factor.tobytes()):
            return True
        key = (state.epoch, model, factor.tobytes(), factor)
        if model not in self._covered:
            if not self.pattern.covers(model):
                return False
            self._covered.add(model)
        solver = context.solver
        values: dict[str, np.ndarray] = {"F": model.F, "H": model.H, "C": model.C}
        if model.K is None:
            R = model.R.copy()
            R[:, 1, 1] *= state.r_accel_factor
            values.update(Q=model.Q, R=R)
        else:
            values.update(K=model.K, S_inv=model.S_inv, S_diag=model.S_diag,
                          var=model.steady_variances)
        anchors = solver.anchors
        stroke = np.concatenate([np.maximum(anchors.length_min, context.length_min),
                                 np.minimum(anchors.length_max, context.length_max)])
        limits = [model.dt, float(context.settings.coupling), context.gate, solver.residual_tol,
                  solver.max_condition, *solver.max_jump]
        values.update(c0=state.c0, range=context.accel_range, stroke=stroke,
                      limits=np.array(limits), Ad=context.Ad_tcp_platform)
        for name, value in values.items():
            self.input(name)[:] = np.ravel(value)
        self._loaded = key
        return True

    def load_state(self, state: EstimatorState) -> None:
        """Make ``u`` hold ``state`` (a copy only when the numpy step took the last sample)."""
        x, P, pose, J_inv = self.state_views
        if state.x is not x:
            x[...] = state.x
            if self.mode == "full":
                P[...] = state.P
            pose[...] = state.pose
            J_inv[...] = state.J_inv

    def store_state(self, state: EstimatorState, *, priors: bool) -> None:
        """Make ``state``'s arrays the views of ``u`` (after a scan); ``priors``: also
        its ``x⁻``, ``P⁻`` from the outputs of the last sample evaluated."""
        x, P, pose, J_inv = self.state_views
        state.x, state.pose, state.J_inv = x, pose, J_inv
        if self.mode == "full":
            state.P = P
        if priors:
            x_prior, _, P_prior, _ = self.outputs[:4]
            state.x_prior = x_prior.copy()
            if self.mode == "full":
                state.P_prior = P_prior.copy()

    def __call__(self, state: EstimatorState) -> bool:
        """Evaluate on ``state`` and the sample in ``u``; True when the common case holds."""
        self.load_state(state)
        self._eval()
        return bool(self.y[self._ok] == 1.0)

    def advance(self, state: EstimatorState) -> None:
        """Make the last call's output state the state (``state``'s arrays become :attr:`state_views`)."""
        self._u_state[:] = self._y_state
        self.store_state(state, priors=False)


def build_compiled_step(context: StepContext, mode: str | None = None) -> CompiledStep | None:
    """The compiled step of ``context``'s machine and filter mode (or ``mode``), or None.

    None when no C compiler works or the model is not one the function is
    built for (two channels, the solver's anchors equal to the geometry's).
    """
    model = context.model(context.dt)
    anchors = context.solver.anchors
    usable = (model.H.shape[1] == N_CHANNELS
              and np.array_equal(anchors.base_anchors, context.base_anchors)
              and np.array_equal(anchors.platform_anchors, context.platform_anchors))
    if not usable:
        return None
    # The structural zeros of the models of any step length: those of two
    # unrelated lengths (a zero of one length alone is a coincidence).
    pattern = StepPattern.of(model, context.model(context.dt * PATTERN_PROBE_FACTOR))
    mode = model.mode if mode is None else mode
    function = compiled_step_function(anchors, mode, model.n, pattern)
    return None if function is None else CompiledStep(function, mode, model.n, pattern)


def compiled_step(kernel: CompiledStep, context: StepContext, state: EstimatorState,
                  sample: Sample) -> tuple[EstimatorState, PoseEstimate] | None:
    """:func:`~hexapod.pipeline.kernels.numpy_step.numpy_step` by the compiled function.

    Returns None, with ``state`` untouched, where the numpy step must decide.
    """
    if state.k == 0 or sample.restart or state.mismatch_any or not sample.accel_ok.all():
        return None
    return compiled_readings(kernel, context, state, sample.t, sample.encoders, sample.accels,
                             sample.flags)


def compiled_readings(kernel: CompiledStep, context: StepContext, state: EstimatorState,
                      t: float, encoders: np.ndarray, accels: np.ndarray, flags: int
                      ) -> tuple[EstimatorState, PoseEstimate] | None:
    """The compiled step of a started, consistent ``state`` on readings in SI units.

    The checks the compiled function makes itself (finite readings, none at
    its range, every gate passed, FK converged in the stroke) need not come
    first: where one fails it returns None with ``state`` untouched, and the
    caller takes the checked path. ``flags``: the bits decided at the edge.
    """
    model = context.model(t - state.t)
    if not kernel.load(context, state, model):
        return None
    kernel.enc[:] = encoders
    kernel.acc[:] = accels
    kernel.acc_raw[:] = accels
    if not kernel(state):
        return None
    return state, _take(kernel, context, state, model, t, flags)


def _take(kernel: CompiledStep, context: StepContext, state: EstimatorState, model: BankModel,
          t: float, flags: int) -> PoseEstimate:
    """Make the evaluated step the state's; the estimate of it."""
    x_prior, _, P_prior, _ = kernel.outputs[:4]
    state.model = model
    # Views of the output buffer: valid until the next evaluation, which either
    # replaces them (taken) or is followed by the numpy step, which does.
    state.x_prior = x_prior
    if model.K is None:
        state.P_prior = P_prior
    kernel.advance(state)
    state.innovations, state.innovation_variances = kernel.innovations
    state.mark_common_case()
    state.t = t
    state.k += 1
    if kernel.kappa[0] > NEAR_SINGULAR_CONDITION:
        flags |= PoseFlag.NEAR_SINGULAR
    # One copy of the outputs the estimate keeps, and views of it.
    L, rates, length_cov, nis, cov = kernel.estimate_views(kernel.y[kernel.block].copy())
    platform = pin.XYZQUATToSE3(state.pose)
    return PoseEstimate(t=t, pose=platform * context.T_platform_tcp, covariance=cov,
                        platform_pose=platform, lengths=L, length_covariance=length_cov,
                        length_rates=rates, nis=nis, nis_dof=_BOTH_CHANNELS, flags=int(flags))


__all__ = ["CompiledStep", "build_compiled_step", "compiled_readings", "compiled_step"]
