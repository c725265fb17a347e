"""Tests of the pose estimator: accuracy on the twin, consistency, streaming = batch, faults."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from hexapod.errors import DataError
from hexapod.io import PoseFlag, Recording
from hexapod.model import Hexapod
from hexapod.pipeline import (
    EstimatorSettings,
    PoseEstimator,
    accuracy,
    encoder_only_poses,
    nees_interval,
    tcp_covariance,
)
from hexapod.pipeline.batch import run_recording
from hexapod.pipeline.kernels import pose_kinematics
from hexapod.twin.hexapod_twin import TwinRun
from kinematics import ik_jacobian
from kinematics.covariance import propagate_pose_covariance
from kinematics.forward import ForwardSolver


def _with(recording: Recording, **arrays: np.ndarray) -> Recording:
    values = {name: getattr(recording, name) for name in
              ("t", "encoders", "accels", "temperatures", "reference")}
    values.update(arrays)
    return Recording(**values, source="test")


def test_cached_jacobian_equals_kinematics(hexapod: Hexapod, solver: ForwardSolver,
                                           short_run: TwinRun) -> None:
    est = PoseEstimator(hexapod, solver=solver)
    g = hexapod.geometry
    for pose in short_run.platform_poses[::500]:
        J = pose_kinematics(est.context, pose).J
        np.testing.assert_allclose(J, ik_jacobian(g.base_anchors, g.platform_anchors, pose),
                                   rtol=0, atol=1e-14)


def test_tcp_covariance_is_the_linear_law_of_kinematics(hexapod: Hexapod,
                                                        solver: ForwardSolver) -> None:
    g = hexapod.geometry
    rng = np.random.default_rng(4)
    A = rng.normal(size=(6, 6)) * 1e-6
    P_L = A @ A.T
    lengths = g.home_lengths + rng.normal(size=6) * 1e-3
    reference = propagate_pose_covariance(solver, lengths, P_L, T_platform_tcp=g.T_platform_tcp)
    pose = pin.SE3ToXYZQUAT(solver.solve(lengths).pose)
    J = ik_jacobian(g.base_anchors, g.platform_anchors, pose)
    np.testing.assert_allclose(tcp_covariance(J, P_L, g.T_platform_tcp), reference.P_pose,
                               rtol=1e-9, atol=1e-24)


def test_fused_beats_encoder_and_coupling_matters(hexapod: Hexapod, solver: ForwardSolver,
                                                  short_run: TwinRun,
                                                  told: EstimatorSettings) -> None:
    # Short-run version of benchmarks/bench_accuracy.py. Measured on this
    # seed: encoder 17.0 µm, fused causal 13.4, smoothed 13.3, causal
    # without coupling 14.4. The run is deterministic, so the bounds only
    # need a margin for platform round-off (2-7 %); they fail if the fusion
    # or the coupling stop working.
    rec = short_run.recording
    skip = 200  # the 0.2 s warm-up
    encoder = accuracy(encoder_only_poses(hexapod, rec, solver), rec.reference, skip=skip)
    causal, smoothed = run_recording(PoseEstimator(hexapod, told, solver=solver), rec, smooth=True)
    uncoupled = PoseEstimator(hexapod, told.with_changes(coupling=False), solver=solver).run(rec)
    fused = accuracy(causal.poses, rec.reference, causal.covariances, skip=skip)
    assert fused.position_rms_um <= 0.85 * encoder.position_rms_um
    assert accuracy(smoothed.poses, rec.reference, skip=skip).position_rms_um \
        <= 0.85 * encoder.position_rms_um
    assert accuracy(uncoupled.poses, rec.reference, skip=skip).position_rms_um \
        >= 1.05 * fused.position_rms_um
    # One run's NEES is correlated in time; [χ²₆ mean interval of 1 run] is a loose check.
    lo, hi = nees_interval(6, 1)
    assert lo <= fused.nees_mean <= hi


def test_streaming_equals_batch(hexapod: Hexapod, solver: ForwardSolver,
                                short_run: TwinRun, told: EstimatorSettings) -> None:
    rec = short_run.recording.slice(0, 400)
    est = PoseEstimator(hexapod, told, solver=solver)
    batch = est.run(rec)
    est.set_dt(rec.dt)
    for k in (0, 1, 2):
        step = est.step(rec.t[k], rec.encoders[k], rec.accels[k], rec.temperatures[k])
        np.testing.assert_array_equal(step.lengths, batch.lengths[k])
    for k in range(3, 400):
        step = est.step(rec.t[k], rec.encoders[k], rec.accels[k], rec.temperatures[k])
    np.testing.assert_allclose(step.covariance, batch.covariances[-1], rtol=1e-12)
    assert step.ok and step.nis.shape == (6,) and step.nis_dof.tolist() == [2] * 6


def test_steady_filter_converges_to_full(hexapod: Hexapod, solver: ForwardSolver,
                                         short_run: TwinRun, told: EstimatorSettings) -> None:
    rec = short_run.recording.slice(0, 1500)
    full = PoseEstimator(hexapod, told, solver=solver).run(rec)
    steady = PoseEstimator(hexapod, told.with_changes(filter_mode="steady"), solver=solver).run(rec)
    # After the prior's transient (~0.3 s) the gains agree; the remaining
    # difference is far below the 5 µm length error of either.
    late = slice(1000, None)
    assert np.abs(full.lengths[late] - steady.lengths[late]).max() < 1e-6
    np.testing.assert_allclose(np.sqrt(steady.length_variances[-1]),
                               np.sqrt(full.length_variances[-1]), rtol=0.02)


def test_encoder_spike_is_gated_and_flagged(hexapod: Hexapod, solver: ForwardSolver,
                                            short_run: TwinRun, told: EstimatorSettings) -> None:
    rec = short_run.recording.slice(0, 1800)
    enc = rec.encoders.copy()
    enc[1500, 2] += 1e-3  # a 1 mm spike on leg 3
    clean = PoseEstimator(hexapod, told, solver=solver).run(rec)
    spiked = PoseEstimator(hexapod, told, solver=solver).run(_with(rec, encoders=enc))
    expected = int(PoseFlag.ENCODER_REJECTED | PoseFlag.STRUT3)
    assert spiked.flags[1500] & expected == expected
    assert np.count_nonzero(spiked.flags[300:] & PoseFlag.ENCODER_REJECTED) == 1
    # The pose barely notices: the rejected sample costs one prediction.
    assert np.abs(spiked.poses - clean.poses).max() < 2e-6


def test_saturated_accelerometer_is_flagged_and_skipped(hexapod: Hexapod, solver: ForwardSolver,
                                                        short_run: TwinRun,
                                                        told: EstimatorSettings) -> None:
    rec = short_run.recording.slice(0, 1200)
    acc = rec.accels.copy()
    limit = EstimatorSettings().accelerometers[1].range_m_s2
    acc[800:900, 1] = limit  # leg 2 pinned at +2 g for 0.1 s
    out = PoseEstimator(hexapod, told, solver=solver).run(_with(rec, accels=acc))
    expected = int(PoseFlag.ACCEL_SATURATED | PoseFlag.STRUT2)
    assert np.all(out.flags[800:900] & expected == expected)
    assert not np.any(out.flags[300:800] & PoseFlag.ACCEL_SATURATED)
    assert np.isfinite(out.poses).all()
    err = np.linalg.norm(out.poses[:, :3] - rec.reference[:, :3], axis=1)
    assert err.max() < 60e-6  # the encoder carries the strut through the gap


def test_strut_out_of_stroke_gives_flagged_rows_only(hexapod: Hexapod, solver: ForwardSolver,
                                                     short_run: TwinRun,
                                                     told: EstimatorSettings) -> None:
    rec = short_run.recording.slice(0, 1300)
    enc = rec.encoders.copy()
    enc[1000:1100, 3] = hexapod.geometry.length_max + 0.01  # leg 4 beyond its stroke
    settings = told.with_changes(max_rejections=1)  # accept the jump at once
    out = PoseEstimator(hexapod, settings, solver=solver).run(_with(rec, encoders=enc))
    bad = (out.flags & PoseFlag.NO_POSE) != 0
    assert bad[1005:1095].all()
    assert np.all(out.flags[bad] & (PoseFlag.OUT_OF_STROKE | PoseFlag.STRUT4))
    assert np.isnan(out.poses[bad]).all() and np.isnan(out.covariances[bad]).all()
    assert np.isfinite(out.poses[~bad]).all()
    assert np.count_nonzero(bad) < 150


def test_step_rejects_bad_input(hexapod: Hexapod, solver: ForwardSolver,
                                short_run: TwinRun, told: EstimatorSettings) -> None:
    rec = short_run.recording
    est = PoseEstimator(hexapod, told, solver=solver)
    est.step(rec.t[0], rec.encoders[0], rec.accels[0])
    bad = rec.accels[1].copy()
    bad[4] = np.nan
    with pytest.raises(DataError, match=r"accels\[4\] \(leg 5\): nan sample; expected finite"):
        est.step(rec.t[1], rec.encoders[1], bad)
    with pytest.raises(DataError, match=r"t: 0.0 s after 0.0 s; expected a time after"):
        est.step(rec.t[0], rec.encoders[2], rec.accels[2])
    with pytest.raises(DataError, match=r"encoders: shape \(5,\); expected \(6,\) m"):
        est.step(rec.t[1], rec.encoders[1][:5], rec.accels[1])


def test_volts_read_as_m_s2_are_refused(hexapod: Hexapod, solver: ForwardSolver,
                                        short_run: TwinRun, told: EstimatorSettings) -> None:
    from estimation.sensors.accelerometer import acceleration_to_volts

    rec = short_run.recording.slice(0, 400)
    spec = EstimatorSettings().accelerometers[0]
    volts = _with(rec, accels=acceleration_to_volts(rec.accels, spec))
    with pytest.raises(DataError, match=r"column 'acc1': rest level 3.4\d* m/s2; .*it looks like V"):
        PoseEstimator(hexapod, told, solver=solver).run(volts)
    as_volts = PoseEstimator(hexapod, told.with_changes(accel_units="V"), solver=solver).run(volts)
    as_si = PoseEstimator(hexapod, told, solver=solver).run(rec)
    np.testing.assert_allclose(as_volts.lengths, as_si.lengths, atol=1e-9)


@pytest.mark.parametrize("units", ["V", "m/s2"])
def test_vectorised_accel_conversion_equals_per_strut(hexapod: Hexapod, solver: ForwardSolver,
                                                      units: str) -> None:
    from estimation.correction.temperature import compensate_temperature
    from estimation.sensors.accelerometer import volts_to_acceleration

    est = PoseEstimator(hexapod, EstimatorSettings(accel_units=units), solver=solver)
    specs = est.settings.accelerometers
    assert all(s == specs[0] for s in specs)  # six equal specs: the vectorised branch
    rng = np.random.default_rng(11)
    readings = rng.uniform(0.5, 4.5, 6) if units == "V" else rng.normal(0.0, 5.0, 6)
    temps = rng.uniform(15.0, 35.0, 6)
    a, saturated = est.accelerations(readings, temps)
    si = [float(volts_to_acceleration(readings[i], specs[i])) if units == "V" else readings[i]
          for i in range(6)]
    expected = [float(compensate_temperature(si[i], temps[i], specs[i])) for i in range(6)]
    np.testing.assert_array_equal(a, expected)
    np.testing.assert_array_equal(saturated, np.abs(si) >= est.context.accel_range)


@pytest.mark.parametrize(("call", "message"), [
    (lambda h, s: PoseEstimator(None), r"hexapod: None; expected a hexapod.Hexapod"),  # type: ignore[arg-type]
    (lambda h, s: PoseEstimator(h, {"coupling": False}, solver=s),
     r"settings: \{'coupling': False\}; expected EstimatorSettings, a Config"),
    (lambda h, s: PoseEstimator(h, solver="fast"), r"solver: 'fast'; expected a kinematics.ForwardSolver"),  # type: ignore[arg-type]
    (lambda h, s: PoseEstimator(h, solver=s).run(None), r"recording: None; expected a hexapod.io.Recording"),  # type: ignore[arg-type]
    (lambda h, s: PoseEstimator(h, solver=s, dt=-1.0), r"dt: -1.0 s; expected a finite period > 0"),
    (lambda h, s: PoseEstimator(h, solver=s).step("now", np.ones(6), np.ones(6)),
     r"t: 'now'; expected a finite time in s"),
    (lambda h, s: PoseEstimator(h, solver=s).step(0.0, "x", np.ones(6)),
     r"encoders: 'x'; expected \(6,\) numbers in m"),
    (lambda h, s: PoseEstimator(h, model=42, solver=s),
     r"model: 42; expected a MachineIdentification, a model file path or a Config"),
])
def test_bad_arguments_raise_the_projects_errors(hexapod: Hexapod, solver: ForwardSolver,
                                                 call, message: str) -> None:  # type: ignore[no-untyped-def]
    from hexapod.errors import HexapodError

    with pytest.raises(HexapodError, match=message):
        call(hexapod, solver)


def test_a_conservative_stream_warns_once_and_flags_no_model(hexapod: Hexapod,
                                                             solver: ForwardSolver,
                                                             short_run: TwinRun) -> None:
    rec = short_run.recording
    est = PoseEstimator(hexapod, solver=solver)
    with pytest.warns(UserWarning, match="no identified strut model") as caught:
        estimates = [est.step(rec.t[k], rec.encoders[k], rec.accels[k]) for k in range(5)]
    assert len(caught) == 1
    assert all(e.flags & PoseFlag.NO_MODEL for e in estimates)
