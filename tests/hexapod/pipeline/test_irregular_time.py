"""Irregular time: jittered timestamps are estimated as well as regular ones; a gap restarts."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from hexapod.io import PoseFlag, Recording
from hexapod.model import Hexapod
from hexapod.pipeline import EstimatorSettings, PoseEstimator, accuracy
from hexapod.twin.hexapod_twin import HexapodTwinSpec, simulate_hexapod
from kinematics.forward import ForwardSolver


@pytest.fixture(scope="module")
def runs(hexapod: Hexapod, solver: ForwardSolver, toolpath_of):  # type: ignore[no-untyped-def]
    """The short toolpath on the default twin, regular and with ±50 µs timestamp jitter.

    Physics at 20 kHz, so a sample can be taken one physics step (50 µs, 5 %
    of the 1 ms period) early or late.
    """
    base = HexapodTwinSpec().with_struts(oversample=20)
    path = toolpath_of(hexapod, dt=5e-5)
    regular = simulate_hexapod(hexapod, path, base, seed=6, solver=solver)
    jittered = simulate_hexapod(hexapod, path, replace(base, sample_jitter_s=50e-6), seed=6,
                                solver=solver)
    return regular, jittered


def test_jittered_time_is_as_accurate_as_regular(hexapod: Hexapod, solver: ForwardSolver,
                                                 runs, told: EstimatorSettings) -> None:  # type: ignore[no-untyped-def]
    regular, jittered = runs
    steps = np.diff(jittered.recording.t)
    assert steps.min() < 0.96e-3 and steps.max() > 1.04e-3  # really jittered
    results = {}
    for name, run in (("regular", regular), ("jittered", jittered)):
        out = PoseEstimator(hexapod, told, solver=solver).run(run.recording)
        results[name] = accuracy(out.poses, run.recording.reference, out.covariances, skip=200)
        # Timestamps within ±5 % of their instants are plain jitter: not flagged.
        assert not np.any(out.flags & PoseFlag.TIME_IRREGULAR)
    # The goal: within 5 % of the regular-time result (position and orientation).
    r, j = results["regular"], results["jittered"]
    assert j.position_rms_um <= 1.05 * r.position_rms_um
    assert j.orientation_rms_urad <= 1.05 * r.orientation_rms_urad
    # Discretised with the nominal period instead, the jitter would cost the
    # filters v·δt = 0.1 m/s × 50 µs = 5 µm of strut length now and then.


def test_streaming_step_takes_each_steps_own_length(hexapod: Hexapod, solver: ForwardSolver,
                                                    runs, told: EstimatorSettings) -> None:  # type: ignore[no-untyped-def]
    rec = runs[1].recording.slice(0, 600)
    batch = PoseEstimator(hexapod, told, solver=solver).run(rec)
    est = PoseEstimator(hexapod, told, solver=solver, dt=rec.dt)
    for k in range(len(rec)):
        step = est.step(rec.t[k], rec.encoders[k], rec.accels[k], rec.temperatures[k])
    np.testing.assert_allclose(step.lengths, batch.lengths[-1], rtol=1e-12)


def test_a_gap_restarts_the_filters_and_is_flagged(hexapod: Hexapod, solver: ForwardSolver,
                                                   runs, told: EstimatorSettings) -> None:  # type: ignore[no-untyped-def]
    rec = runs[0].recording.slice(0, 1200)
    t = rec.t.copy()
    t[700:] += 0.05  # 50 ms lost: beyond max_gap_factor (10) periods
    gapped = Recording(t=t, encoders=rec.encoders, accels=rec.accels,
                       temperatures=rec.temperatures, reference=rec.reference, source="gap")
    out = PoseEstimator(hexapod, told, solver=solver).run(gapped, smooth=True)
    assert out.flags[700] & PoseFlag.RESTART and out.flags[700] & PoseFlag.TIME_IRREGULAR
    assert not np.any(out.flags[201:700] & PoseFlag.RESTART)
    err = np.linalg.norm(out.poses[:, :3] - rec.reference[:, :3], axis=1)
    assert err.max() < 60e-6  # the restart is on the encoders: no jump, no divergence
