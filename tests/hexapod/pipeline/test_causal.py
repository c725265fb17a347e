"""The batch causal pass (compiled scan, held covariance, monitor judged per run) equals the stream."""

from __future__ import annotations

import numpy as np
import pytest

from hexapod.io.recording import Recording
from hexapod.io.results import PoseFlag
from hexapod.model import Hexapod
from hexapod.pipeline import EstimatorSettings, PoseEstimator
from hexapod.pipeline import causal as causal_module
from hexapod.pipeline.edge import recording_samples
from hexapod.twin.hexapod_twin import TwinRun
from kinematics import rt_to_xyzquat
from kinematics.forward import ForwardSolver

#: The issue's bar: batch equals the streaming loop to 1e-9 (relative; positions near
#: zero absolutely within 1e-14 m, the round-off of a 1 m coordinate).
RTOL = 1e-9
POSITION_ATOL_M = 1e-14


def _stream(est: PoseEstimator, rec: Recording) -> dict[str, np.ndarray]:
    """The streaming loop over the same checked samples (the numpy step where it must)."""
    est.set_dt(rec.dt)
    samples = recording_samples(est, rec)
    out = [est.step_sample(samples.sample(k)) for k in range(len(rec))]
    return {"poses": _xyzquat(out),
            "covariances": np.array([e.covariance for e in out]),
            "lengths": np.array([e.lengths for e in out]),
            "variances": np.array([np.diag(e.length_covariance) for e in out]),
            "nis": np.array([e.nis for e in out]),
            "flags": np.array([e.flags for e in out])}


def _xyzquat(estimates: list) -> np.ndarray:
    """The estimates' poses as XYZQUAT rows: ``se3_to_xyzquat`` of each, in one vectorised call."""
    return rt_to_xyzquat(np.array([e.pose.rotation for e in estimates]),
                         np.array([e.pose.translation for e in estimates]))


def _assert_equal(batch, stream: dict[str, np.ndarray]) -> None:  # type: ignore[no-untyped-def]
    np.testing.assert_array_equal(batch.flags, stream["flags"])
    ok = (batch.flags & PoseFlag.NO_POSE) == 0
    np.testing.assert_allclose(batch.poses[ok, :3], stream["poses"][ok, :3], rtol=RTOL,
                               atol=POSITION_ATOL_M)
    np.testing.assert_allclose(batch.poses[ok, 3:], stream["poses"][ok, 3:], rtol=0, atol=RTOL)
    scale = np.abs(stream["covariances"][ok]).max(axis=(1, 2))[:, None, None]
    np.testing.assert_allclose(batch.covariances[ok] / scale, stream["covariances"][ok] / scale,
                               rtol=0, atol=RTOL)
    np.testing.assert_allclose(batch.lengths, stream["lengths"], rtol=RTOL)
    np.testing.assert_allclose(batch.length_variances, stream["variances"], rtol=RTOL)
    np.testing.assert_allclose(batch.nis, stream["nis"], rtol=RTOL, atol=1e-7)


def _troubled(rec: Recording, hexapod: Hexapod) -> Recording:
    """A spike, a saturated accelerometer, a strut beyond its stroke, a 30 ms gap, and
    strut 5's accelerometer 4× noisier than its model for 0.4 s (the consistency monitor
    raises a mismatch in the middle of a scan, which must stop where the stream does)."""
    enc, acc = rec.encoders.copy(), rec.accels.copy()
    acc[1700:2100, 4] += 0.04 * np.random.default_rng(1).standard_normal(400)
    enc[1500, 2] += 1e-3
    acc[800:850, 1] = EstimatorSettings().accelerometers[1].range_m_s2
    enc[1000:1020, 3] = hexapod.geometry.length_max + 0.01
    t = rec.t.copy()
    t[1200:] += 0.03
    return Recording(t=t, encoders=enc, accels=acc, temperatures=rec.temperatures, source="test")


def _count_scans(monkeypatch: pytest.MonkeyPatch) -> list[int]:
    taken: list[int] = []
    original = causal_module._CausalPass._scan_run

    def counting(self, k: int, end: int) -> int:  # type: ignore[no-untyped-def]
        n = original(self, k, end)
        taken.append(n)
        return n

    monkeypatch.setattr(causal_module._CausalPass, "_scan_run", counting)
    return taken


@pytest.mark.parametrize("mode", ["full", "steady"])
def test_batch_equals_streaming_through_faults_gaps_and_a_wrong_model(
        monkeypatch: pytest.MonkeyPatch, hexapod: Hexapod, solver: ForwardSolver,
        short_run: TwinRun, told: EstimatorSettings, mode: str) -> None:
    settings = told.with_changes(filter_mode=mode, faults=None, max_rejections=1)
    rec = _troubled(short_run.recording, hexapod)
    stream = _stream(PoseEstimator(hexapod, settings, solver=solver), rec)
    taken = _count_scans(monkeypatch)
    batch = PoseEstimator(hexapod, settings, solver=solver).run(rec)
    assert sum(taken) > 0.5 * len(rec)  # the scan carried most of the run
    flags = stream["flags"]
    for bit in (PoseFlag.ENCODER_REJECTED, PoseFlag.ACCEL_SATURATED, PoseFlag.NO_POSE,
                PoseFlag.TIME_IRREGULAR, PoseFlag.MODEL_MISMATCH):
        assert (flags & bit).any(), bit
    _assert_equal(batch, stream)


def test_held_covariance_gives_the_streaming_numbers(monkeypatch: pytest.MonkeyPatch,
                                                     hexapod: Hexapod, solver: ForwardSolver,
                                                     laps_recording: Recording,
                                                     told: EstimatorSettings) -> None:
    # 20 laps of the short run (it starts and ends at rest at home): the full
    # filter's covariance converges (its slowest state, the accelerometer bias, in
    # ~30 s) and the scan holds it.
    long = laps_recording
    held: list[int] = []
    original = causal_module._CausalPass._scan_run

    def watching(self, k: int, end: int) -> int:  # type: ignore[no-untyped-def]
        out = original(self, k, end)
        if self.held is not None:
            held.append(out)
        return out

    monkeypatch.setattr(causal_module._CausalPass, "_scan_run", watching)
    settings = told.with_changes(faults=None)
    batch = PoseEstimator(hexapod, settings, solver=solver).run(long)
    assert sum(held) > 0.2 * len(long)
    _assert_equal(batch, _stream(PoseEstimator(hexapod, settings, solver=solver), long))


def test_batch_without_a_compiler_is_the_numpy_stream(hexapod: Hexapod, solver: ForwardSolver,
                                                      short_run: TwinRun,
                                                      told: EstimatorSettings) -> None:
    rec = short_run.recording.slice(0, 600)
    settings = told.with_changes(faults=None)
    est = PoseEstimator(hexapod, settings, solver=solver, compiled_step=False)
    assert est.batch_scan() is None
    batch = est.run(rec)
    _assert_equal(batch, _stream(PoseEstimator(hexapod, settings, solver=solver,
                                               compiled_step=False), rec))


def test_run_in_chunks_gives_the_numbers_of_one_run(hexapod: Hexapod, solver: ForwardSolver,
                                                    short_run: TwinRun,
                                                    told: EstimatorSettings) -> None:
    rec = _troubled(short_run.recording, hexapod)
    whole = PoseEstimator(hexapod, told, solver=solver).run(rec)
    pieces = list(PoseEstimator(hexapod, told, solver=solver).run_chunks(rec, chunk=700))
    assert [len(p) for p in pieces] == [700, 700, 700, len(rec) - 2100]
    for name in ("t", "poses", "covariances", "platform_poses", "lengths", "length_variances",
                 "nis", "flags"):
        np.testing.assert_array_equal(np.concatenate([getattr(p, name) for p in pieces]),
                                      getattr(whole, name), err_msg=name)
    assert whole.faults is not None and pieces[1].faults is not None
    np.testing.assert_array_equal(pieces[1].faults.bits, whole.faults.bits[:, 700:1400])


def test_the_fast_step_gives_the_batch_numbers_and_still_refuses_bad_input(
        monkeypatch: pytest.MonkeyPatch, hexapod: Hexapod, solver: ForwardSolver,
        short_run: TwinRun, told: EstimatorSettings) -> None:
    # A float64 stream in m/s² without temperatures goes straight to the compiled step.
    from estimation.errors import DataError
    from hexapod.pipeline import estimator as estimator_module

    rec = _troubled(short_run.recording, hexapod)
    rec = Recording(t=rec.t, encoders=rec.encoders, accels=rec.accels, source="no temperatures")
    settings = told.with_changes(faults=None, max_rejections=1)
    batch = PoseEstimator(hexapod, settings, solver=solver).run(rec)
    fast: list[bool] = []
    original = estimator_module.compiled_readings

    def counting(*args: object) -> object:
        out = original(*args)  # type: ignore[arg-type]
        fast.append(out is not None)
        return out

    monkeypatch.setattr(estimator_module, "compiled_readings", counting)
    est = PoseEstimator(hexapod, settings, solver=solver)
    est.set_dt(rec.dt)
    steps = [est.step(float(rec.t[k]), rec.encoders[k], rec.accels[k]) for k in range(len(rec))]
    assert sum(fast) > 0.8 * len(rec)
    stream = {"poses": _xyzquat(steps),
              "covariances": np.array([e.covariance for e in steps]),
              "lengths": np.array([e.lengths for e in steps]),
              "variances": np.array([np.diag(e.length_covariance) for e in steps]),
              "nis": np.array([e.nis for e in steps]), "flags": np.array([e.flags for e in steps])}
    _assert_equal(batch, stream)
    # Bad readings still get the checked path's errors, the state untouched.
    k_before = est.state.k
    bad = rec.encoders[0].copy()
    bad[3] = np.nan
    with pytest.raises(DataError, match=r"encoders\[3\] \(leg 4\)"):
        est.step(float(rec.t[-1]) + rec.dt, bad, rec.accels[0])
    with pytest.raises(DataError, match="strictly increasing"):
        est.step(float(rec.t[-1]), rec.encoders[0], rec.accels[0])
    assert est.state.k == k_before
