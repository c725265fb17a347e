"""The six struts' physics guard: flags a too-soft strut model, lets go, and batch = stream."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from hexapod.io.results import PoseFlag
from hexapod.model import Hexapod
from hexapod.pipeline import EstimatorSettings, PoseEstimator
from hexapod.pipeline.edge import recording_samples
from hexapod.pipeline.guard import StrutGuards
from hexapod.twin.hexapod_twin import TwinRun
from kinematics.forward import ForwardSolver


def _soft(told: EstimatorSettings, factor: float) -> EstimatorSettings:
    """Strut 1 told ``factor`` × its true mode; no monitor, so the guard alone acts."""
    filters = list(told.filters)
    filters[0] = replace(filters[0], mode_frequency_hz=filters[0].mode_frequency_hz * factor)
    return told.with_filters(tuple(filters), "test").with_changes(monitor=None)


@pytest.mark.parametrize("factor", [0.3, 3.0])
def test_a_wrong_mode_is_guarded_the_same_in_batch_and_stream(
        hexapod: Hexapod, solver: ForwardSolver, short_run: TwinRun, told: EstimatorSettings,
        factor: float) -> None:
    settings = _soft(told, factor)
    rec = short_run.recording
    batch = PoseEstimator(hexapod, settings, solver=solver).run(rec)
    est = PoseEstimator(hexapod, settings, solver=solver)
    est.set_dt(rec.dt)
    samples = recording_samples(est, rec)
    stream = [est.step_sample(samples.sample(k)) for k in range(len(rec))]
    np.testing.assert_array_equal(batch.flags, [e.flags for e in stream])
    np.testing.assert_allclose(batch.lengths, [e.lengths for e in stream], rtol=1e-9)
    guarded = (batch.flags & PoseFlag.MODEL_MISMATCH) != 0
    if factor < 1:
        # A mode at 0.3x (8 Hz for 26 Hz) lets strut 1 run away from its encoder in the
        # moves; the guard holds it, flags strut 1, and lets go at rest.
        assert guarded.any()
        assert np.all(batch.flags[guarded] & PoseFlag.strut(0))
        assert not guarded[-200:].any()
    else:
        # Too stiff a model only follows the encoder more closely: nothing to guard.
        assert not guarded.any()


def test_pieces_and_steps_decide_as_one_batch(hexapod: Hexapod) -> None:
    rng = np.random.default_rng(4)
    n = 900
    g = hexapod.geometry
    platform = np.tile(np.asarray(g.home_pose, dtype=float), (n, 1))
    platform[:, 2] += 1e-3 * np.sin(np.linspace(0, 6, n))
    departures = rng.normal(size=(n, 6)) * 2e-5
    accels = rng.normal(size=(n, 6)) + 9.0
    flags = np.zeros(n, dtype=np.int64)
    flags[300:310] = int(PoseFlag.NO_POSE)
    whole = StrutGuards(g, EstimatorSettings(), 1e-3).judge(platform, departures, accels, flags)
    pieces = StrutGuards(g, EstimatorSettings(), 1e-3)
    parts = [pieces.judge(platform[a:b], departures[a:b], accels[a:b], flags[a:b])
             for a, b in ((0, 250), (250, 251), (251, 900))]
    for i in range(3):
        np.testing.assert_array_equal(np.concatenate([p[i] for p in parts]), whole[i])
    assert 0 < whole[2].sum() < whole[2].size
