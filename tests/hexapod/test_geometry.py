"""Geometry validation and the default machine's workspace."""

from __future__ import annotations

import numpy as np
import pytest

from hexapod import GeometryError, HexapodGeometry
from hexapod.geometry import DEFAULT_SYMMETRIC
from hexapod.workspace import DEFAULT_WORKSPACE


def test_default_machine_meets_its_specification(geometry):
    assert geometry.stroke >= 0.300  # at least the paper's strut stroke
    # every pose of the full 5^6 grid over ±100 mm, ±10° is reachable (stroke and joint cones)
    assert DEFAULT_WORKSPACE.translation_m == pytest.approx(0.1)
    assert np.degrees(DEFAULT_WORKSPACE.rotation_rad) == pytest.approx(10.0)
    assert DEFAULT_WORKSPACE.reachable_fraction(geometry, points_per_axis=5) == 1.0


def test_symmetric_layout_is_threefold_symmetric():
    g = HexapodGeometry.default()
    np.testing.assert_allclose(g.home_lengths, g.home_lengths[0], rtol=1e-14)
    np.testing.assert_allclose(np.linalg.norm(g.base_anchors, axis=1), DEFAULT_SYMMETRIC["base_radius"])


def test_dict_round_trip():
    g = HexapodGeometry.default()
    g2 = HexapodGeometry.from_dict(g.to_dict())
    np.testing.assert_array_equal(g2.base_anchors, g.base_anchors)
    np.testing.assert_array_equal(g2.tcp_offset, g.tcp_offset)
    assert g2.length_max == g.length_max


def test_geometry_is_immutable():
    g = HexapodGeometry.default()
    with pytest.raises(AttributeError):
        g.length_min = 0.5
    with pytest.raises(ValueError, match="read-only"):
        g.base_anchors[0, 0] = 1.0


def _arrays_kwargs(g: HexapodGeometry) -> dict:
    return dict(stroke=(g.length_min, g.length_max), home_pose=g.home_pose,
                base_cone=g.base_cone_rad, platform_cone=g.platform_cone_rad)


def test_a_joint_shared_by_two_legs_is_accepted_three_is_not():
    g = HexapodGeometry.default()
    base = g.base_anchors.copy()
    base[3] = base[1]
    shared = HexapodGeometry.from_arrays(base, g.platform_anchors, **_arrays_kwargs(g))
    assert shared.layout == "5-6"
    base[5] = base[1]
    with pytest.raises(GeometryError, match=r"base_anchors: legs \[2, 4, 6\] share one joint"):
        HexapodGeometry.from_arrays(base, g.platform_anchors, **_arrays_kwargs(g))


def test_nearly_coincident_anchors_are_rejected():
    # 10 um apart: neither one shared joint nor two distinct ones, most likely a typo
    g = HexapodGeometry.default()
    base = g.base_anchors.copy()
    base[3] = base[1] + [1e-5, 0.0, 0.0]
    with pytest.raises(GeometryError, match=r"base_anchors: anchors 2 and 4 are 1e-05 m apart"):
        HexapodGeometry.from_arrays(base, g.platform_anchors, **_arrays_kwargs(g))


def test_collinear_anchors_are_rejected():
    g = HexapodGeometry.default()
    line = np.array([[x, 0.0, 0.0] for x in np.linspace(-0.3, 0.3, 6)])
    with pytest.raises(GeometryError, match="platform_anchors: the 6 distinct joint centres are collinear"):
        HexapodGeometry.from_arrays(g.base_anchors, line, **_arrays_kwargs(g))


def test_singular_home_is_rejected():
    # all six legs in parallel vertical pairs: the layout cannot resist a yaw at home
    base = HexapodGeometry.default().base_anchors
    with pytest.raises(GeometryError, match="condition number"):
        HexapodGeometry.from_arrays(base, base, stroke=(0.8, 1.4), home_pose=[0, 0, 1, 0, 0, 0, 1],
                                    base_cone=0.5, platform_cone=0.5)


def test_stroke_and_home_are_checked():
    with pytest.raises(GeometryError, match="expected 0 < length_min < length_max"):
        HexapodGeometry.symmetric(**{**DEFAULT_SYMMETRIC, "length_min": 1.5}, degrees=True)
    with pytest.raises(GeometryError, match=r"home_pose: leg 1 length 1\.07\d+ m outside the stroke"):
        HexapodGeometry.symmetric(**{**DEFAULT_SYMMETRIC, "length_max": 1.05}, degrees=True)
    with pytest.raises(GeometryError, match=r"base_cone_rad: .* expected in \(0, pi/2\)"):
        HexapodGeometry.symmetric(**{**DEFAULT_SYMMETRIC, "base_cone": 95.0}, degrees=True)
    with pytest.raises(GeometryError, match="unknown keys"):
        HexapodGeometry.from_dict({"symmetric": {"base_radius": 0.5, "radius": 1}})
