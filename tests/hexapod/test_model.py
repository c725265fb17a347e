"""The Pinocchio model: configuration places every leg tip on its anchor; closures hold."""

from __future__ import annotations

import shutil
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import tomli_w

from hexapod import Hexapod, ModelError
from hexapod.workspace import DEFAULT_WORKSPACE
from kinematics import xyzquat_to_se3

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib


def test_configuration_closes_every_loop(hexapod):
    poses = DEFAULT_WORKSPACE.sample(hexapod.geometry, 1000, np.random.default_rng(4))
    model, data = hexapod.model, hexapod.model.createData()
    tips = [hexapod.frame_id(f"leg{i}_rod") for i in range(1, 7)]
    anchors = [hexapod.frame_id(f"platform_anchor{i}") for i in range(1, 7)]
    worst_tip, worst_residual = 0.0, 0.0
    for pose in poses:
        q = hexapod.configuration(pose)
        pin.framesForwardKinematics(model, data, q)
        T = xyzquat_to_se3(pose)
        np.testing.assert_allclose(data.oMf[hexapod.frame_id("platform")].homogeneous, T.homogeneous,
                                   atol=1e-14)
        for tip, anchor in zip(tips, anchors, strict=True):
            gap = data.oMf[tip].translation - data.oMf[anchor].translation
            worst_tip = max(worst_tip, np.linalg.norm(gap))
        worst_residual = max(worst_residual, np.abs(hexapod.closure_residuals(q)).max())
    assert worst_tip < 1e-12
    assert worst_residual < 1e-12


def test_constraint_models_are_six_point_closures(hexapod):
    assert len(hexapod.constraint_models) == 6
    assert [c.leg for c in hexapod.closures] == [1, 2, 3, 4, 5, 6]
    assert all(isinstance(c, pin.PointAnchorConstraintModel) for c in hexapod.constraint_models)
    # a configuration that is not closed shows a residual of the size of the error
    q = hexapod.configuration(hexapod.geometry.home_pose)
    q[hexapod.model.idx_qs[hexapod.model.getJointId("leg3_slide")]] += 0.002
    residual = np.linalg.norm(hexapod.closure_residuals(q), axis=1)
    assert residual[2] == pytest.approx(0.002, rel=1e-9)
    assert np.all(np.delete(residual, 2) < 1e-12)


def test_visual_model_keeps_every_geometry(hexapod):
    names = {g.name for g in hexapod.visual_model.geometryObjects}
    # base + platform + tcp + 6 x (platform joint, cardan, cylinder, rod)
    assert len(names) == 3 + 6 * 4
    for leg in range(1, 7):
        for part in ("cardan", "cylinder", "rod"):
            assert f"leg{leg}_{part}_0" in names


def test_model_has_plausible_inertias(hexapod):
    masses = [hexapod.model.inertias[j].mass for j in range(1, hexapod.model.njoints)]
    assert all(m > 0 for m in masses)


def _copy_shipped(tmp_path: Path) -> Path:
    src = Path(Hexapod.default().urdf_path)
    shutil.copy(src, tmp_path / "h.urdf")
    shutil.copy(src.with_suffix(".closures.toml"), tmp_path / "h.closures.toml")
    return tmp_path / "h.urdf"


def test_urdf_missing_a_leg_is_rejected(tmp_path):
    path = _copy_shipped(tmp_path)
    text = path.read_text().replace('joint name="leg4_slide"', 'joint name="leg4_extend"')
    path.write_text(text)
    with pytest.raises(ModelError, match="joint 'leg4_slide' not found"):
        Hexapod.from_urdf(path)


def test_urdf_missing_a_closure_is_rejected(tmp_path):
    path = _copy_shipped(tmp_path)
    sidecar = path.with_suffix(".closures.toml")
    # Edited as data, not as text: the sidecar's layout is tomli-w's.
    table = tomllib.loads(sidecar.read_text())
    table["closure"] = [c for c in table["closure"] if c["leg"] != 5]
    sidecar.write_text(tomli_w.dumps(table))
    with pytest.raises(ModelError, match=r"closure legs \[1, 2, 3, 4, 6\].*missing \[5\]"):
        Hexapod.from_urdf(path)


def test_missing_sidecar_and_file_are_rejected(tmp_path):
    path = _copy_shipped(tmp_path)
    path.with_suffix(".closures.toml").unlink()
    with pytest.raises(ModelError, match=r"closure sidecar h\.closures\.toml not found"):
        Hexapod.from_urdf(path)
    with pytest.raises(ModelError, match="not found"):
        Hexapod.from_urdf(tmp_path / "nope.urdf")


def test_anchor_mismatch_between_urdf_and_sidecar_is_rejected(tmp_path):
    path = _copy_shipped(tmp_path)
    text = path.read_text()
    marker = 'joint name="platform_anchor2_joint"'
    head, tail = text.split(marker)
    origin_start = tail.index('xyz="') + 5
    tail = tail[:origin_start] + "0.5 " + tail[tail.index(" ", origin_start) + 1:]
    path.write_text(head + marker + tail)
    with pytest.raises(ModelError, match=r"leg 2 platform anchor .* differs from the sidecar"):
        Hexapod.from_urdf(path)


def test_from_geometry_builds_any_machine_and_reuses_the_shipped_one(hexapod):
    from hexapod import HexapodGeometry
    from hexapod.geometry import DEFAULT_SYMMETRIC

    assert Hexapod.from_geometry(hexapod.geometry).urdf_path == hexapod.urdf_path
    wider = HexapodGeometry.symmetric(**{**DEFAULT_SYMMETRIC, "base_radius": 0.7}, degrees=True)
    other = Hexapod.from_geometry(wider)
    assert other.urdf_path is None
    np.testing.assert_allclose(other.geometry.base_anchors, wider.base_anchors)
    q = other.configuration(wider.home_pose)
    assert np.abs(other.closure_residuals(q)).max() < 1e-12
