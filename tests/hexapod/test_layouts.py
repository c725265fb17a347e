"""6-3 and 3-3 machines end to end, layouts from published tables, units, offsets, S-S legs."""

from __future__ import annotations

import shutil
import subprocess

import numpy as np
import pinocchio as pin
import pytest

from hexapod import GeometryError, HexapodGeometry
from hexapod.budget import default_sources, static_budget, validate_linear
from hexapod.errors import ConfigError
from hexapod.geometry import DEFAULT_SYMMETRIC
from hexapod.layouts import from_genhexkins, from_neutral_positions
from hexapod.model import Hexapod
from hexapod.urdf_writer import write_urdf
from hexapod.workspace import DEFAULT_WORKSPACE
from kinematics import ForwardSolver, reachable_mask, read_model_anchors, strut_lengths

LAYOUTS = {
    "6-3": {"platform_pair_angle": 0.0},
    "3-3": {"platform_pair_angle": 0.0, "base_pair_angle": 0.0},
}


def machine(layout: str, **extra) -> HexapodGeometry:
    return HexapodGeometry.symmetric(**{**DEFAULT_SYMMETRIC, **LAYOUTS[layout]}, degrees=True, **extra)


@pytest.fixture(scope="module", params=sorted(LAYOUTS))
def built(request, tmp_path_factory):
    geometry = machine(request.param)
    urdf, _ = write_urdf(geometry, tmp_path_factory.mktemp(request.param) / "hexapod.urdf")
    return request.param, geometry, urdf, Hexapod.from_urdf(urdf)


def test_layout_is_recognised(built):
    layout, geometry, _, _ = built
    assert geometry.layout == layout
    assert geometry.to_dict() == HexapodGeometry.from_dict(geometry.to_dict()).to_dict()


@pytest.mark.skipif(shutil.which("check_urdf") is None,
                    reason="check_urdf not installed (Debian package liburdfdom-tools)")
def test_urdf_passes_check_urdf(built):
    _, _, urdf, _ = built
    result = subprocess.run(["check_urdf", str(urdf)], capture_output=True, text=True, check=False)
    assert result.returncode == 0 and "Error" not in result.stderr, result.stderr
    assert "Successfully Parsed XML" in result.stdout


def test_fk_round_trip_10000_poses(built):
    _, geometry, _, hexapod = built
    poses = DEFAULT_WORKSPACE.sample(geometry, 12000, np.random.default_rng(11))
    poses = poses[reachable_mask(geometry.base_anchors, geometry.platform_anchors, poses,
                                 geometry.limits)][:10000]
    assert len(poses) == 10000
    solver = ForwardSolver.from_model(hexapod.model, home=geometry.home_pose)
    L = strut_lengths(geometry.base_anchors, geometry.platform_anchors, poses)
    res = solver.solve_batch(L)
    assert res.ok.all()
    errors = np.array([
        pin.log6(pin.XYZQUATToSE3(a).inverse() * pin.XYZQUATToSE3(b)).vector
        for a, b in zip(poses, res.poses, strict=True)])
    # relative: translation over the machine's size, rotation in rad
    assert np.abs(errors[:, :3]).max() / geometry.length_scale < 1e-10
    assert np.abs(errors[:, 3:]).max() < 1e-10


def test_model_closes_at_random_poses(built):
    _, geometry, _, hexapod = built
    poses = DEFAULT_WORKSPACE.sample(geometry, 20, np.random.default_rng(2))
    for pose in poses:
        assert np.abs(hexapod.closure_residuals(hexapod.configuration(pose))).max() < 1e-12


def test_budget_linear_law_holds(built):
    """The linear (GUM) budget of the machine agrees with its own Monte Carlo at home."""
    _, geometry, _, _ = built
    budget = static_budget(geometry, default_sources())
    std = budget.combined_std
    assert np.all(np.isfinite(std)) and np.all(std > 0)
    check = validate_linear(geometry, default_sources(), geometry.home_pose, n_samples=4000, seed=5)
    assert check.failed.sum() == 0
    # 4000 samples estimate a std to ~1.1 % (1σ); 5 % is the budget's own agreement bound
    assert np.abs(check.mc_std / check.linear_std - 1).max() < 0.05


def test_budget_report_of_a_3_3_machine(tmp_path):
    """The whole budget study and its report, on a small grid (the report's own code paths)."""
    from hexapod.budget import BudgetSpec, GridSpec, run_study, write_report

    geometry = machine("3-3")
    spec = BudgetSpec(full_grid_points=3, validation_points=2, monte_carlo_samples=400,
                      grid=GridSpec(points=5))
    study = run_study(geometry, spec)
    report = write_report(study, tmp_path).read_text()
    assert report.startswith("# Accuracy budget")
    # 400 samples estimate a std to 1/sqrt(800) = 3.5 % (1σ): 15 % is > 4σ over 65 x 6 values
    assert (study.validation.failed == 0).all()
    assert np.abs(study.validation.relative_difference).max() < 0.15
    grid = study.full_grid
    assert grid.reachable.any() and np.isfinite(grid.position_std[grid.reachable]).all()


def test_too_many_legs_on_one_joint_and_singular_home_are_refused():
    g = HexapodGeometry.default()
    with pytest.raises(GeometryError, match="condition number"):
        # 3-3 with both triangles aligned: the platform can turn about z at home
        HexapodGeometry.symmetric(**{**DEFAULT_SYMMETRIC, "base_pair_angle": 0.0,
                                     "platform_pair_angle": 120.0}, degrees=True)
    base = g.base_anchors.copy()
    base[2:4] = base[1]
    with pytest.raises(GeometryError, match="share one joint"):
        HexapodGeometry.from_arrays(base, g.platform_anchors, stroke=(0.8, 1.4),
                                    home_pose=g.home_pose, base_cone=0.5, platform_cone=0.7)


def test_units_on_table_constructors():
    g = HexapodGeometry.default()
    kw = dict(base_cone=g.base_cone_rad, platform_cone=g.platform_cone_rad)
    in_mm = HexapodGeometry.from_arrays(
        1000 * g.base_anchors, 1000 * g.platform_anchors, stroke=(800.0, 1400.0),
        home_pose=np.r_[1000 * g.home_pose[:3], g.home_pose[3:]],
        tcp_offset=np.r_[1000 * g.tcp_offset[:3], g.tcp_offset[3:]], units="mm", **kw)
    assert np.allclose(in_mm.base_anchors, g.base_anchors, rtol=0, atol=1e-15)
    assert np.allclose(in_mm.home_pose, g.home_pose) and np.allclose(in_mm.tcp_offset, g.tcp_offset)
    assert (in_mm.length_min, in_mm.length_max) == pytest.approx((0.8, 1.4))
    table = {**g.to_dict(), "units": "mm", "base_anchors": (1000 * g.base_anchors).tolist(),
             "platform_anchors": (1000 * g.platform_anchors).tolist(), "stroke": [800.0, 1400.0],
             "home_pose": [0, 0, 1000.0, 0, 0, 0, 1], "tcp_offset": [0, 0, 100.0, 0, 0, 0, 1]}
    assert np.allclose(HexapodGeometry.from_dict(table).platform_anchors, g.platform_anchors)
    with pytest.raises(ConfigError, match=r"units: 'furlong'; expected one of \['inch', 'm', 'mm', 'um'\]"):
        HexapodGeometry.symmetric(**DEFAULT_SYMMETRIC, degrees=True, units="furlong")


def test_length_offset_reaches_the_model(tmp_path):
    offset = np.array([0.6, 0.61, 0.62, 0.63, 0.64, 0.65])
    g = HexapodGeometry.from_dict({**HexapodGeometry.default().to_dict(), "length_offset": offset.tolist()})
    assert np.array_equal(HexapodGeometry.from_dict(g.to_dict()).length_offset, offset)
    urdf, _ = write_urdf(g, tmp_path / "offset.urdf")
    hexapod = Hexapod.from_urdf(urdf)
    anchors = read_model_anchors(hexapod.model)
    assert np.allclose(anchors.length_offset, offset, atol=1e-15)
    assert np.allclose(anchors.length_min, g.length_min) and np.allclose(anchors.length_max, g.length_max)
    q = hexapod.configuration(g.home_pose)
    assert np.abs(hexapod.closure_residuals(q)).max() < 1e-12
    solver = ForwardSolver.from_model(hexapod.model, home=g.home_pose)
    assert np.abs(solver.solve(g.home_lengths + 0.01).pose.translation[2] - 1.0) < 0.1


def test_spherical_spherical_legs_get_a_spin_joint(tmp_path):
    g = machine("3-3", joint_types="SS")
    urdf, _ = write_urdf(g, tmp_path / "ss.urdf")
    hexapod = Hexapod.from_urdf(urdf)
    assert all(hexapod.model.existJointName(f"leg{i}_u3") for i in range(1, 7))
    anchors = read_model_anchors(hexapod.model)
    assert np.abs(anchors.base_anchors - g.base_anchors).max() < 1e-12
    # the spin changes nothing the lengths see: closures hold whatever its angle
    q = hexapod.configuration(g.home_pose)
    spin = hexapod.model.idx_qs[hexapod.model.getJointId("leg1_u3")]
    q[spin:spin + 2] = [np.cos(0.7), np.sin(0.7)]
    assert np.abs(hexapod.closure_residuals(q)).max() < 1e-12
    with pytest.raises(GeometryError, match="joint_types: 'UU'"):
        machine("3-3", joint_types="UU")


def test_genhexkins_and_neutral_tables_agree_on_one_machine():
    # the same machine written in both published conventions, in mm
    g = machine("6-3")
    base_mm, plat_mm = 1000 * g.base_anchors, 1000 * g.platform_anchors
    a = from_genhexkins(base_mm, plat_mm, units="mm", stroke=(800, 1400),
                        home_xyzabc=[0, 0, 1000, 0, 0, 0], base_cone=30, platform_cone=40)
    b = from_neutral_positions(base_mm, plat_mm + np.array([0, 0, 1000.0]), [0, 0, 1000.0], units="mm",
                               stroke=(800, 1400), base_cone=30, platform_cone=40)
    for x in (a, b):
        assert np.allclose(x.base_anchors, g.base_anchors, atol=1e-15)
        assert np.allclose(x.platform_anchors, g.platform_anchors, atol=1e-15)
        assert np.allclose(x.home_lengths, g.home_lengths, rtol=1e-14)
    with pytest.raises(GeometryError, match="give exactly one"):
        from_neutral_positions(base_mm, plat_mm, [0, 0, 0], units="mm", base_cone=30, platform_cone=40)


def test_a_shared_joint_has_one_anchor_error_in_the_budget():
    from hexapod.budget import BaseAnchorErrors
    from hexapod.budget.static import source_factors

    g = machine("3-3")
    (S,) = source_factors(g, [BaseAnchorErrors()], g.home_pose)
    rows = lambda leg: slice(6 + 3 * leg, 9 + 3 * leg)  # noqa: E731
    # legs 1 and 2 (0-based 0, 1) share a base joint: identical error rows, and 3 joints x 3 axes
    assert np.array_equal(S[rows(0)], S[rows(1)])
    assert np.linalg.matrix_rank(S[6:24]) == 9
    (S66,) = source_factors(HexapodGeometry.default(), [BaseAnchorErrors()], g.home_pose)
    assert np.linalg.matrix_rank(S66[6:24]) == 18


def test_estimator_on_a_3_3_machine_beats_its_encoder():
    """Twin run and pose estimator on a 3-3 machine, through the compiled step."""
    from hexapod.pipeline import PoseEstimator, accuracy, encoder_only_poses
    from hexapod.pipeline.kernels import CompiledStep
    from hexapod.twin.hexapod_twin import simulate_hexapod
    from hexapod.twin.randomised import told_settings
    from hexapod.twin.toolpath import MotionLimits, concatenate, linear_move

    g = machine("3-3")
    hexapod = Hexapod.from_geometry(g)
    solver = ForwardSolver.from_model(hexapod.model, home=g.home_pose)
    home = g.T_base_home * g.T_platform_tcp
    goal = home * pin.SE3(pin.exp3(np.array([0.0, 0.01, 0.0])), np.array([0.03, 0.02, -0.01]))
    limits = MotionLimits(feed=0.1, accel=1.5, jerk=30.0)
    path = concatenate(linear_move(home, goal, limits, dt=1e-4, dwell=0.3),
                       linear_move(goal, home, limits, dt=1e-4, dwell=0.3))
    rec = simulate_hexapod(hexapod, path, seed=3, solver=solver).recording
    est = PoseEstimator(hexapod, told_settings(), solver=solver)
    fused = est.run(rec)
    for k in range(3):  # run() works on a copy of the estimator: stream to build its own kernel
        est.step(rec.t[k], rec.encoders[k], rec.accels[k])
    assert isinstance(est._kernel, CompiledStep)  # the compiled step was built for this machine
    skip = 200  # the 0.2 s warm-up
    encoder = accuracy(encoder_only_poses(hexapod, rec, solver), rec.reference, skip=skip)
    # measured on this seed: encoder 15.5 µm rms, fused 12.1 µm (0.78; the default machine's
    # short run gives 0.79); deterministic, so 0.9 leaves room for round-off yet fails if fusion breaks
    fused_rms = accuracy(fused.poses, rec.reference, skip=skip).position_rms_um
    assert fused_rms <= 0.9 * encoder.position_rms_um
