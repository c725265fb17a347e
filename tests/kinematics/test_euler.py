"""Euler-angle helpers: the convention named in the call, as scipy's Rotation; poses out and back."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from scipy.spatial.transform import Rotation

from kinematics.errors import KinematicsError
from kinematics.euler import from_euler, to_euler
from kinematics.se3 import quaternion_to_matrix, xyzquat_to_se3


@pytest.mark.parametrize("seq", ["xyz", "XYZ", "zyx", "ZYX", "zxz", "ZXZ"])
def test_matches_scipy_and_inverts(seq):
    rng = np.random.default_rng(0)
    angles = rng.uniform(-60, 60, size=(50, 3))
    t = rng.normal(size=(50, 3))
    x = from_euler(seq, angles, t, degrees=True)
    assert x.shape == (50, 7) and np.all(x[:, 6] >= 0)
    R = Rotation.from_euler(seq, angles, degrees=True).as_matrix()
    assert np.abs(quaternion_to_matrix(x[:, 3:]) - R).max() < 1e-14
    assert np.array_equal(x[:, :3], t)
    back = to_euler(seq, x, degrees=True)
    assert np.abs(from_euler(seq, back, t, degrees=True) - x).max() < 1e-14
    if seq[0].lower() != seq[2].lower():  # Tait-Bryan: within ±90° the triple itself comes back
        assert np.abs(back - angles).max() < 1e-10


def test_conventions_differ_as_documented():
    a = [10.0, 20.0, 30.0]
    # extrinsic x-y-z is intrinsic Z-Y-X, and differs from intrinsic X-Y-Z
    assert np.allclose(from_euler("xyz", a, degrees=True), from_euler("ZYX", a[::-1], degrees=True))
    assert not np.allclose(from_euler("xyz", a, degrees=True), from_euler("XYZ", a, degrees=True))
    Rx, Ry, Rz = (pin.exp3(np.radians(v) * e) for v, e in zip(a, np.eye(3), strict=True))
    assert np.allclose(xyzquat_to_se3(from_euler("xyz", a, degrees=True)).rotation, Rz @ Ry @ Rx)


def test_se3_in_and_radians():
    T = pin.SE3(pin.exp3(np.array([0.1, -0.2, 0.3])), np.array([1.0, 2.0, 3.0]))
    angles = to_euler("XYZ", T)
    assert angles.shape == (3,)
    assert np.allclose(xyzquat_to_se3(from_euler("XYZ", angles, T.translation)).homogeneous,
                       T.homogeneous)


def test_bad_sequence_is_named():
    with pytest.raises(KinematicsError, match=r"seq: 'xYz'; expected three axis letters"):
        from_euler("xYz", [0, 0, 0])
    with pytest.raises(KinematicsError, match=r"angles: shape \(2,\)"):
        from_euler("xyz", [0, 0])
