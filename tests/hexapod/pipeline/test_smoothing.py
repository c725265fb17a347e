"""The compiled smoother equals the numpy RTS reference, through breaks and held stretches."""

from __future__ import annotations

import numpy as np

from hexapod.io.recording import Recording
from hexapod.model import Hexapod
from hexapod.pipeline import EstimatorSettings, PoseEstimator
from hexapod.pipeline import smoothing as smoothing_module
from hexapod.pipeline.causal import causal_pass
from hexapod.pipeline.edge import recording_samples
from hexapod.twin.hexapod_twin import TwinRun
from kinematics.forward import ForwardSolver

#: Two valid orders of the same arithmetic: the scaled prediction's condition number
#: (~3e4 on the default filter) times the round-off, carried along the backward
#: recursion's memory (~1000 samples): ~1e-9 of each state's scale.
RTOL = 1e-8


def _history(hexapod: Hexapod, solver: ForwardSolver, rec: Recording,
             settings: EstimatorSettings):  # type: ignore[no-untyped-def]
    est = PoseEstimator(hexapod, settings, solver=solver)
    est.set_dt(rec.dt)
    out, F = causal_pass(est, recording_samples(est, rec), history=True)
    return (out.history, out.covariance_history), F, est.context.model(est.dt).C[:, 0]


def _reference(history, F, c0):  # type: ignore[no-untyped-def]
    symbols, n = smoothing_module._SYMBOLS, history[0]["x"].shape[-1]
    saved = symbols.get(n, "absent")
    symbols[n] = None  # no compiler: the numpy recursion
    try:
        return smoothing_module.smooth_history(*history, F, c0)
    finally:
        if saved == "absent":
            del symbols[n]
        else:
            symbols[n] = saved


def test_compiled_smoother_equals_the_reference_across_breaks(
        hexapod: Hexapod, solver: ForwardSolver, short_run: TwinRun,
        told: EstimatorSettings) -> None:
    rec = short_run.recording
    enc = rec.encoders.copy()
    enc[1500, 2] += 1e-3  # a rejected encoder: a break on strut 3
    t = rec.t.copy()
    t[1200:] += 0.03  # a gap: every strut restarts
    rec = Recording(t=t, encoders=enc, accels=rec.accels, temperatures=rec.temperatures)
    history, F, c0 = _history(hexapod, solver, rec, told.with_changes(max_rejections=1))
    assert history[0]["breaks"][1200].all() and history[0]["breaks"][1500, 2]
    assert smoothing_module._symbol(history[0]["x"].shape[-1]) is not None
    xs, var = smoothing_module.smooth_history(*history, F, c0)
    xs_ref, var_ref = _reference(history, F, c0)
    scale = np.abs(xs_ref).max(axis=0, keepdims=True) + 1e-300
    np.testing.assert_allclose(xs / scale, xs_ref / scale, rtol=0, atol=RTOL)
    np.testing.assert_allclose(var, var_ref, rtol=RTOL)
    # a break: the sample before it keeps its filtered state
    np.testing.assert_array_equal(xs[1199], history[0]["x"][1199])


def test_held_stretches_smooth_as_the_reference(hexapod: Hexapod, solver: ForwardSolver,
                                                laps_recording: Recording,
                                                told: EstimatorSettings) -> None:
    long = laps_recording  # 20 laps: the causal pass holds its covariance after ~30 s
    history, F, c0 = _history(hexapod, solver, long, told.with_changes(faults=None))
    held = np.diff(history[1].index) == 0  # one stored covariance for a held stretch
    assert held.mean() > 0.2
    assert len(history[1].tables()[1]) < 0.8 * len(long)
    xs, var = smoothing_module.smooth_history(*history, F, c0)
    xs_ref, var_ref = _reference(history, F, c0)
    scale = np.abs(xs_ref).max(axis=0, keepdims=True) + 1e-300
    np.testing.assert_allclose(xs / scale, xs_ref / scale, rtol=0, atol=RTOL)
    np.testing.assert_allclose(var, var_ref, rtol=RTOL)
