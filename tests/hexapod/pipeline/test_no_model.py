"""``NO_MODEL`` on every row of every strut that runs the conservative model, named by its bit."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from estimation.identification import conservative_spec, is_conservative
from hexapod.io import Recording
from hexapod.io.results import PoseFlag
from hexapod.model import Hexapod
from hexapod.pipeline import EstimatorSettings, PoseEstimator
from hexapod.pipeline.identify import KNOWN_FIELDS
from hexapod.twin.hexapod_twin import TwinRun
from kinematics.forward import ForwardSolver

ALL_SIX = int(np.bitwise_or.reduce([int(PoseFlag.strut(i)) for i in range(6)]))


def _one_unidentified(told: EstimatorSettings, strut: int) -> EstimatorSettings:
    # What identification leaves of a strut it could not identify: the conservative model
    # with the fields the model file knows (the six must have the same states).
    filters = list(told.filters)
    filters[strut] = replace(conservative_spec(r_encoder=filters[strut].r_encoder),
                             **{k: getattr(filters[strut], k) for k in KNOWN_FIELDS})
    return told.with_filters(tuple(filters), "identified on a recording")


def test_conservative_marks() -> None:
    assert is_conservative(conservative_spec(r_encoder=1e-14, r_accel=1e-3))
    assert not is_conservative(EstimatorSettings().filters[0])  # the shipped prior: not these marks
    assert EstimatorSettings().conservative_struts == (True,) * 6
    assert EstimatorSettings().no_model_flags == int(PoseFlag.NO_MODEL) | ALL_SIX


def test_an_unidentified_strut_flags_every_row(hexapod: Hexapod, solver: ForwardSolver,
                                               short_run: TwinRun, told: EstimatorSettings) -> None:
    settings = _one_unidentified(told, 3)
    assert settings.identified and settings.conservative_struts == (False, False, False, True,
                                                                     False, False)
    assert told.no_model_flags == 0
    want = int(PoseFlag.NO_MODEL | PoseFlag.STRUT4)
    est = PoseEstimator(hexapod, settings, solver=solver)
    for out in (est.run(short_run.recording), est.run(short_run.recording, smooth=True)):
        assert np.all(out.flags & want == want)
    # Streaming, the same bits on every sample.
    est.reset()
    rec = short_run.recording
    for k in range(30):
        assert est.step(float(rec.t[k]), rec.encoders[k], rec.accels[k]).flags & want == want


def test_a_run_too_short_to_identify_is_no_model_on_every_row(hexapod: Hexapod,
                                                              solver: ForwardSolver,
                                                              short_run: TwinRun) -> None:
    # 30 rows identify nothing: all six struts run the conservative model, every row says so.
    rec = short_run.recording
    short = Recording(t=rec.t[:30], encoders=rec.encoders[:30], accels=rec.accels[:30],
                      source="30 rows")
    est = PoseEstimator(hexapod, solver=solver)
    out = est.run(short)
    ran = est.last_identification.settings  # run() leaves est as it was; this is what it ran
    assert ran.identified and ran.conservative_struts == (True,) * 6
    assert np.all(out.flags & int(PoseFlag.NO_MODEL))
    assert np.all(out.flags & ALL_SIX == ALL_SIX)
