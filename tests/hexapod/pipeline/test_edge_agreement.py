"""The reader and the estimator judge a time base by one rule (:mod:`hexapod.edge_rules`).

A file the estimator accepts is read, a file the reader refuses the estimator
refuses too, and for the same timestamps the reader's irregular steps and
gaps are the rows the batch pass and the streaming step flag.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from hexapod.edge_rules import TimeRules, check_time
from hexapod.errors import DataError
from hexapod.io import PoseFlag, Recording, read_recording, write_recording
from hexapod.model import Hexapod
from hexapod.pipeline import EstimatorSettings, PoseEstimator
from hexapod.pipeline.batch import check_accel_units
from hexapod.twin.hexapod_twin import TwinRun
from kinematics.forward import ForwardSolver

N = 900


def _retimed(run: TwinRun, t: np.ndarray) -> Recording:
    rec = run.recording.slice(0, len(t))
    return Recording(t=t, encoders=rec.encoders, accels=rec.accels,
                     temperatures=rec.temperatures, reference=rec.reference, source="r.csv")


def _awkward_time(seed: int) -> np.ndarray:
    """1 ms steps jittered ±6 %, with a short step, a long one and a gap of 20 periods."""
    rng = np.random.default_rng(seed)
    steps = 1e-3 * (1 + rng.uniform(-0.06, 0.06, N - 1))
    steps[300] = 0.4e-3
    steps[400] = 3e-3
    steps[600] = 20e-3
    return np.concatenate([[0.0], np.cumsum(steps)])


def _streamed_flags(estimator: PoseEstimator, rec: Recording) -> np.ndarray:
    flags = np.empty(len(rec), dtype=np.int64)
    for k in range(len(rec)):
        flags[k] = estimator.step(rec.t[k], rec.encoders[k], rec.accels[k],
                                  rec.temperatures[k]).flags
    return flags


def test_a_file_with_a_gap_of_twenty_periods_is_read_and_the_filters_restart_there(
        tmp_path: Path, hexapod: Hexapod, solver: ForwardSolver, short_run: TwinRun,
        told: EstimatorSettings) -> None:
    t = np.arange(N) * 1e-3
    t[500:] += 19e-3  # 20 periods between rows 500 and 501 (1-based), over max_gap_factor (10)
    path = write_recording(tmp_path / "r.csv", _retimed(short_run, t))
    rec = read_recording(path)
    assert len(rec) == N
    assert any("filters restart" in note and "before row 501" in note for note in rec.notes)
    flags = PoseEstimator(hexapod, told, solver=solver).run(rec).flags
    assert flags[500] & PoseFlag.RESTART and flags[500] & PoseFlag.TIME_IRREGULAR
    assert not np.any(flags[201:500] & (PoseFlag.RESTART | PoseFlag.TIME_IRREGULAR))
    streamed = _streamed_flags(PoseEstimator(hexapod, told, solver=solver, dt=rec.dt), rec)
    assert streamed[500] & PoseFlag.RESTART


@pytest.mark.parametrize("rules", [None, TimeRules(dt_tolerance=0.02, max_gap_factor=2.5)],
                         ids=["shipped", "tight"])
def test_reader_batch_and_stream_flag_the_same_steps(
        tmp_path: Path, hexapod: Hexapod, solver: ForwardSolver, short_run: TwinRun,
        told: EstimatorSettings, rules: TimeRules | None) -> None:
    settings = told if rules is None else told.with_changes(
        dt_tolerance=rules.dt_tolerance, max_gap_factor=rules.max_gap_factor)
    path = write_recording(tmp_path / "r.csv", _retimed(short_run, _awkward_time(2)))
    rec = read_recording(path, rules=settings.time_rules)
    base = check_time(rec.t, rules=settings.time_rules)
    read_irregular = np.array(base.irregular_rows) - 1  # 1-based data rows -> sample index
    read_restarts = np.array(base.restarts) - 1
    assert read_irregular.size and read_restarts.size
    batch = PoseEstimator(hexapod, settings, solver=solver).run(rec).flags
    stream = _streamed_flags(PoseEstimator(hexapod, settings, solver=solver, dt=rec.dt), rec)
    for flags in (batch, stream):
        np.testing.assert_array_equal(np.flatnonzero(flags & PoseFlag.TIME_IRREGULAR), read_irregular)
        assert np.all(flags[read_restarts] & PoseFlag.RESTART)
    if rules is None:  # ±6 % jitter is plain jitter under the shipped tolerance (±10 %)
        np.testing.assert_array_equal(read_irregular, [301, 401, 601])
        np.testing.assert_array_equal(read_restarts, [601])


@pytest.mark.parametrize("seed", range(4))
def test_any_increasing_time_the_estimator_takes_is_read(seed: int, hexapod: Hexapod,
                                                         solver: ForwardSolver,
                                                         short_run: TwinRun,
                                                         told: EstimatorSettings) -> None:
    # Steps from a hundredth to fifty periods: the estimator takes every one, so does the reader.
    rng = np.random.default_rng(seed)
    steps = 1e-3 * np.exp(rng.uniform(np.log(0.01), np.log(50.0), 299))
    t = np.concatenate([[0.0], np.cumsum(steps)])
    rec = _retimed(short_run, t)
    base = check_time(t, rules=told.time_rules)
    flags = PoseEstimator(hexapod, told, solver=solver).run(rec).flags
    np.testing.assert_array_equal(np.flatnonzero(flags & PoseFlag.TIME_IRREGULAR),
                                  np.array(base.irregular_rows, dtype=int) - 1)


@pytest.mark.parametrize("where, value", [(100, "duplicate"), (100, "backwards")])
def test_what_the_reader_refuses_the_estimator_refuses(where: int, value: str, hexapod: Hexapod,
                                                       solver: ForwardSolver, short_run: TwinRun,
                                                       told: EstimatorSettings) -> None:
    t = np.arange(300) * 1e-3
    t[where] = t[where - 1] if value == "duplicate" else t[where - 1] - 1e-4
    with pytest.raises(DataError, match=rf"row {where + 1}, column 't'"):
        check_time(t)
    rec = _retimed(short_run, t)
    with pytest.raises(DataError, match=rf"row {where + 1}, column 't'"):
        PoseEstimator(hexapod, told, solver=solver).run(rec)
    est = PoseEstimator(hexapod, told, solver=solver)
    with pytest.raises(DataError, match=r"t: .* expected a time after the last sample's"):
        for k in range(where + 1):
            est.step(rec.t[k], rec.encoders[k], rec.accels[k], rec.temperatures[k])


def test_the_command_line_and_the_estimator_check_accelerometer_units_alike(
        hexapod: Hexapod, solver: ForwardSolver, short_run: TwinRun,
        told: EstimatorSettings) -> None:
    from hexapod.encoder_corrections import EncoderCorrections
    from hexapod.pipeline.service import Machine, check_six_strut_units

    machine = Machine(hexapod, told, EncoderCorrections.none(), solver)
    rec = short_run.recording.slice(0, 400)
    in_g = Recording(t=rec.t, encoders=rec.encoders, accels=rec.accels / 9.80665,
                     temperatures=rec.temperatures, source="r.csv")
    messages = []
    for check in (lambda: check_six_strut_units(in_g, machine),
                  lambda: check_accel_units(PoseEstimator(hexapod, told, solver=solver), in_g),
                  lambda: PoseEstimator(hexapod, told, solver=solver).run(in_g)):
        with pytest.raises(DataError) as error:
            check()
        messages.append(str(error.value))
    assert len(set(messages)) == 1 and "it looks like g: use --accel-units g" in messages[0]
