"""The two kernels of the estimator's step: the compiled one gives the numpy one's numbers."""

from __future__ import annotations

from dataclasses import replace

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest

from estimation.filters.models import StrutModelSpec
from estimation.sensors.accelerometer import acceleration_to_volts
from estimation.sensors.units import m_s2_to_g
from hexapod.errors import DataError
from hexapod.geometry import HexapodGeometry
from hexapod.io import PoseFlag, Recording
from hexapod.model import Hexapod
from hexapod.pipeline import EstimatorSettings, PoseEstimator
from hexapod.pipeline import estimator as estimator_module
from hexapod.pipeline.kernels import CompiledStep, step_function
from hexapod.pipeline.kernels.step_function import step_layout
from hexapod.twin.hexapod_twin import TwinRun, simulate_hexapod
from kinematics.forward import ForwardSolver
from kinematics.forward_codegen import householder_inverse

#: The two paths differ only in the order of floating-point operations (C code
#: against numpy/LAPACK): 1e-16 relative, amplified by the pose feedback of the
#: coupling and by the innovation's cancellation (µm out of 1 m) to ~1e-10.
RTOL = 1e-9
#: Positions near zero (the platform's x, y at home) carry the round-off of a
#: 1 m coordinate, ~1e-16 m: compared absolutely below this [m].
POSITION_ATOL_M = 1e-14


def _faulty(recording: Recording, hexapod: Hexapod) -> Recording:
    """The recording with an encoder spike, a saturated accelerometer and a strut out of stroke."""
    enc, acc = recording.encoders.copy(), recording.accels.copy()
    enc[1500, 2] += 1e-3  # leg 3: a 1 mm spike (gated)
    acc[800:850, 1] = EstimatorSettings().accelerometers[1].range_m_s2  # leg 2 pinned at +2 g
    enc[1000:1020, 3] = hexapod.geometry.length_max + 0.01  # leg 4 beyond its stroke
    return Recording(t=recording.t, encoders=enc, accels=acc,
                     temperatures=recording.temperatures, reference=recording.reference,
                     source="test")


def _stream(est: PoseEstimator, rec: Recording) -> list:
    est.set_dt(rec.dt)
    return [est.step(rec.t[k], rec.encoders[k], rec.accels[k], rec.temperatures[k])
            for k in range(len(rec))]


def _count_compiled(monkeypatch: pytest.MonkeyPatch) -> list[bool]:
    """Record, per call of the compiled step, whether it took the sample."""
    taken: list[bool] = []
    original = estimator_module.compiled_step

    def counting(*args: object) -> object:
        out = original(*args)  # type: ignore[arg-type]
        taken.append(out is not None)
        return out

    monkeypatch.setattr(estimator_module, "compiled_step", counting)
    return taken


def _assert_same(reference: list, fast: list) -> None:
    np.testing.assert_array_equal([e.flags for e in fast], [e.flags for e in reference])
    for a, b in zip(reference, fast, strict=True):
        xa, xb = pin.SE3ToXYZQUAT(a.pose), pin.SE3ToXYZQUAT(b.pose)
        np.testing.assert_allclose(xb[:3], xa[:3], rtol=RTOL, atol=POSITION_ATOL_M)
        np.testing.assert_allclose(xb[3:], xa[3:], rtol=0, atol=RTOL)  # unit quaternion
        if a.ok:
            scale = np.abs(a.covariance).max()
            np.testing.assert_allclose(b.covariance, a.covariance, rtol=0, atol=RTOL * scale)
        else:
            np.testing.assert_array_equal(b.covariance, a.covariance)
        np.testing.assert_allclose(b.lengths, a.lengths, rtol=RTOL)
        np.testing.assert_allclose(b.length_covariance, a.length_covariance, rtol=RTOL)
        np.testing.assert_allclose(b.length_rates, a.length_rates, rtol=0, atol=RTOL * 1e-1)
        # NIS = y²/S with y ~ µm from ~1 m lengths: round-off of 1e-16 m is 1e-10 of y.
        np.testing.assert_allclose(b.nis, a.nis, rtol=RTOL, atol=1e-7)
        np.testing.assert_array_equal(b.nis_dof, a.nis_dof)


@pytest.mark.filterwarnings("ignore:PoseEstimator. no identified")
@pytest.mark.parametrize("mode", ["full", "steady"])
def test_compiled_step_equals_numpy_step(monkeypatch: pytest.MonkeyPatch, hexapod: Hexapod,
                                         solver: ForwardSolver, short_run: TwinRun,
                                         told: EstimatorSettings, mode: str) -> None:
    rec = _faulty(short_run.recording.slice(0, 1800), hexapod)
    settings = told.with_changes(filter_mode=mode, max_rejections=1)
    reference = _stream(PoseEstimator(hexapod, settings, solver=solver, compiled_step=False), rec)
    compiled = _count_compiled(monkeypatch)
    est = PoseEstimator(hexapod, settings, solver=solver)
    fast = _stream(est, rec)
    assert isinstance(est._kernel, CompiledStep)
    # The compiled path carries the stream; every fault goes to the numpy path.
    assert sum(compiled) > 0.9 * len(rec)
    for k in (1000, 1500):
        assert not compiled[k - 1]  # tried from the second sample on
    flags = np.array([e.flags for e in reference])
    assert flags[1500] & PoseFlag.ENCODER_REJECTED and flags[800] & PoseFlag.ACCEL_SATURATED
    assert flags[1005] & PoseFlag.NO_POSE
    _assert_same(reference, fast)


@pytest.fixture(scope="module")
def another_machine(toolpath_of) -> tuple[Hexapod, Recording]:  # type: ignore[no-untyped-def]
    """A machine unlike the default (radii, pair angles, height, TCP offset) and the first
    900 samples of its twin along the short toolpath (seed 5)."""
    geometry = HexapodGeometry.symmetric(
        base_radius=0.45, platform_radius=0.28, base_pair_angle=24.0, platform_pair_angle=14.0,
        home_height=0.85, length_min=0.65, length_max=1.25, base_cone=30.0, platform_cone=40.0,
        tcp_offset=(0.01, -0.02, 0.15), degrees=True)
    hexapod = Hexapod.from_geometry(geometry)
    solver = ForwardSolver.from_model(hexapod.model, home=geometry.home_pose)
    run = simulate_hexapod(hexapod, toolpath_of(hexapod), seed=5, solver=solver)
    return hexapod, run.recording.slice(0, 900)


@pytest.mark.filterwarnings("ignore:PoseEstimator. no identified")
@pytest.mark.parametrize("units", ["V", "g"])
def test_compiled_equals_numpy_on_another_machine(units: str, another_machine) -> None:  # type: ignore[no-untyped-def]
    # Another machine, six different strut models, accelerometers read in V or g, and a
    # jittered clock.
    hexapod, rec = another_machine
    solver = ForwardSolver.from_model(hexapod.model, home=hexapod.geometry.home_pose)
    rng = np.random.default_rng(2)
    t = rec.t + rng.uniform(-0.03, 0.03, len(rec)) * rec.dt
    settings = EstimatorSettings(accel_units=units)
    spec = settings.accelerometers[0]
    accels = acceleration_to_volts(rec.accels, spec) if units == "V" else m_s2_to_g(rec.accels)
    rec = Recording(t=t, encoders=rec.encoders, accels=accels, temperatures=rec.temperatures,
                    source="jittered")
    filters = tuple(replace(StrutModelSpec(), mode_frequency_hz=f, mode_damping=z)
                    for f, z in zip([22.0, 35.0, 48.0, 61.0, 90.0, 140.0],
                                    [0.01, 0.02, 0.04, 0.05, 0.07, 0.08], strict=True))
    settings = settings.with_filters(filters, "test")
    reference = _stream(PoseEstimator(hexapod, settings, solver=solver, compiled_step=False), rec)
    est = PoseEstimator(hexapod, settings, solver=solver)
    fast = _stream(est, rec)
    assert isinstance(est._kernel, CompiledStep)
    _assert_same(reference, fast)


def test_bad_input_raises_and_keeps_the_state(hexapod: Hexapod, solver: ForwardSolver,
                                              short_run: TwinRun, told: EstimatorSettings) -> None:
    rec = short_run.recording.slice(0, 40)
    reference = PoseEstimator(hexapod, told, solver=solver, compiled_step=False)
    est = PoseEstimator(hexapod, told, solver=solver)
    for k in range(20):
        expected = reference.step(rec.t[k], rec.encoders[k], rec.accels[k])
        est.step(rec.t[k], rec.encoders[k], rec.accels[k])
    assert isinstance(est._kernel, CompiledStep)
    bad = rec.accels[20].copy()
    bad[4] = np.inf
    with pytest.raises(DataError, match=r"accels\[4\] \(leg 5\): inf sample; expected finite"):
        est.step(rec.t[20], rec.encoders[20], bad)
    with pytest.raises(DataError, match=r"t: .* expected a time after the last sample's"):
        est.step(rec.t[19], rec.encoders[20], rec.accels[20])
    with pytest.raises(DataError, match=r"t: nan; expected a finite time in s"):
        est.step(float("nan"), rec.encoders[20], rec.accels[20])
    with pytest.raises(DataError, match=r"encoders: shape \(5,\); expected \(6,\) m"):
        est.step(rec.t[20], rec.encoders[20][:5], rec.accels[20])
    with pytest.raises(DataError, match=r"temperatures: shape \(\); expected \(6,\) degC"):
        est.step(rec.t[20], rec.encoders[20], rec.accels[20], 22.0)  # type: ignore[arg-type]
    # The refused samples changed nothing: the stream continues as if they never came.
    for k in range(20, 40):
        expected = reference.step(rec.t[k], rec.encoders[k], rec.accels[k])
        got = est.step(rec.t[k], rec.encoders[k], rec.accels[k])
    np.testing.assert_allclose(got.lengths, expected.lengths, rtol=RTOL)
    np.testing.assert_allclose(got.pose.translation, expected.pose.translation, rtol=RTOL)


def test_no_compiler_falls_back_to_numpy(monkeypatch: pytest.MonkeyPatch, hexapod: Hexapod,
                                         solver: ForwardSolver, short_run: TwinRun,
                                         told: EstimatorSettings) -> None:
    monkeypatch.setattr(step_function, "_COMPILED", {})
    monkeypatch.setattr(step_function, "compile_function", lambda f: None)
    rec = short_run.recording.slice(0, 50)
    est = PoseEstimator(hexapod, told, solver=solver)
    out = est.run(rec)
    for k in range(3):  # the stream falls back too (run() works on a copy of the estimator)
        est.step(rec.t[k], rec.encoders[k], rec.accels[k])
    assert est._kernel is False
    expected = PoseEstimator(hexapod, told, solver=solver, compiled_step=False).run(rec)
    np.testing.assert_array_equal(out.poses, expected.poses)


def test_householder_inverse_matches_lapack() -> None:
    rng = np.random.default_rng(7)
    A = ca.SX.sym("A", 6, 6)
    inverse = ca.Function("inv", [A], [householder_inverse(A)])
    for cond in (1.0, 1e2, 1e4, 1e6):
        U, _, Vt = np.linalg.svd(rng.normal(size=(6, 6)))
        M = U @ np.diag(np.geomspace(1.0, 1.0 / cond, 6)) @ Vt
        M[0] = -M[0]  # a negative leading entry exercises the reflector's sign choice
        expected = np.linalg.inv(M)
        # Both are backward stable: forward errors up to ~κ·ε relative.
        np.testing.assert_allclose(np.array(inverse(M)), expected, rtol=0,
                                   atol=50 * cond * 2.2e-16 * np.abs(expected).max())


@pytest.mark.parametrize("mode", ["full", "steady"])
def test_layout_state_is_first_and_aligned(mode: str) -> None:
    lay = step_layout(mode, 8)
    for key in ("x", "P", "pose", "J_inv"):
        assert lay.inputs[key] == lay.outputs[key]
    assert max(lay.inputs[k][1] for k in ("x", "P", "pose", "J_inv")) == lay.n_state
