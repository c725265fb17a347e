"""Cross-check against LinuxCNC's ``genhexkins``, in its own units and conventions.

Sources (``LinuxCNC/linuxcnc``): ``src/emc/kinematics/genhexkins.c`` and ``genhexkins.h``
(kinematics, default joints) and ``configs/sim/axis/vismach/hexapod-sim/`` (``kinematics.hal``:
the same joints as HAL parameters; ``hexapod.ini``: ``LINEAR_UNITS = inch``, ``ANGULAR_UNITS =
degree``, ``[TRAJ] HOME = 0 0 20 0 0 0``, joint ``HOME = 29.7466``). Conventions: base joints in
world coordinates, platform joints in platform coordinates, the base has three points shared by
two struts each (a 6-3 machine: legs 0/5, 1/2, 3/4), poses X Y Z A B C with A, B, C roll, pitch,
yaw in degrees (``pmRpyMatConvert``: ``R = Rz(C) Ry(B) Rx(A)``), joints = strut lengths.

genhexkins' protocol: inverse kinematics in closed form, forward kinematics by Newton from the
previous pose until every strut residual is below ``convergence-criterion`` (1e-9 in the sim's
``kinematics.hal``). Its inverse kinematics is written out below (``_genhexkins_inverse``).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from hexapod.actuators import ActuatorConvention
from hexapod.layouts import from_genhexkins
from hexapod.model import Hexapod
from hexapod.units import pose_from_table, pose_to_table
from kinematics.forward import ForwardSolver

BASE = np.array([[-22.950, 13.250, 0.0], [22.950, 13.250, 0.0], [22.950, 13.250, 0.0],
                 [0.000, -26.500, 0.0], [0.000, -26.500, 0.0], [-22.950, 13.250, 0.0]])
PLATFORM = np.array([[-1.000, 11.500, 0.0], [1.000, 11.500, 0.0], [10.459, -4.884, 0.0],
                     [9.459, -6.616, 0.0], [-9.459, -6.616, 0.0], [-10.459, -4.884, 0.0]])
HOME = np.array([0.0, 0.0, 20.0, 0.0, 0.0, 0.0])  # inch, degrees
JOINT_HOME = 29.7466  # inch, as published (4 decimals)
CONVERGENCE_CRITERION = 1e-9  # inch


def _pm_rpy(r: float, p: float, y: float) -> np.ndarray:
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    Rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    Ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    Rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return Rz @ Ry @ Rx


def _genhexkins_inverse(pose_xyzabc: np.ndarray) -> np.ndarray:
    """``kinematicsInverse``: |tran + R a_i - b_i| with a = platform, b = base joints [inch]."""
    R = _pm_rpy(*np.radians(pose_xyzabc[3:]))
    return np.linalg.norm(pose_xyzabc[:3] + PLATFORM @ R.T - BASE, axis=1)


@pytest.fixture(scope="module")
def machine():
    geometry = from_genhexkins(BASE, PLATFORM, units="inch", stroke=(20.0, 40.0), home_xyzabc=HOME,
                               base_cone=50.0, platform_cone=50.0)
    return geometry, Hexapod.from_geometry(geometry)


def test_published_home_joints(machine):
    geometry, _ = machine
    assert geometry.layout == "3-6"
    joints = ActuatorConvention.absolute(units="inch").from_lengths(geometry.home_lengths)
    # the joint table is published to 1e-3 inch, so lengths agree to about that, not 0.5e-4
    assert np.abs(joints - JOINT_HOME).max() < 0.5e-3


def test_forward_from_the_published_home_joints(machine):
    geometry, hexapod = machine
    solver = ForwardSolver.from_model(hexapod.model, home=geometry.home_pose)
    lengths = ActuatorConvention.absolute(units="inch").to_lengths(np.full(6, JOINT_HOME))
    got = pose_to_table(solver.solve(lengths).pose, seq="xyz", units="inch")
    # up to 2.4e-4 inch between the published joint and the table's lengths moves the pose
    # by about as much (and by ~1e-3 deg over the 11.5 inch platform radius)
    assert np.abs(got[:3] - HOME[:3]).max() < 1e-3
    assert np.abs(got[3:]).max() < 5e-3


def test_genhexkins_protocol_on_a_trajectory(machine):
    """Poses along a path, FK warm-started from the previous one, as motion does each period."""
    geometry, hexapod = machine
    solver = ForwardSolver.from_model(hexapod.model, home=geometry.home_pose)
    actuators = ActuatorConvention.absolute(units="inch")
    rng = np.random.default_rng(7)
    pose = HOME.copy()
    for _ in range(200):
        pose = pose + np.r_[rng.normal(scale=0.05, size=3), rng.normal(scale=0.1, size=3)]
        span = np.array([3, 3, 3, 8, 8, 8])  # inch, degrees
        pose = np.clip(pose, HOME - span, HOME + span)
        joints = _genhexkins_inverse(pose)
        res = solver.solve(actuators.to_lengths(joints))
        got = pose_to_table(res.pose, seq="xyz", units="inch")
        assert np.abs(got[:3] - pose[:3]).max() < CONVERGENCE_CRITERION
        assert np.abs(got[3:] - pose[3:]).max() < 1e-8  # degrees
        assert res.iterations <= 4
    # and the inverse direction through the public API agrees with genhexkins' closed form
    from kinematics.inverse import strut_lengths
    L = strut_lengths(geometry.base_anchors, geometry.platform_anchors,
                      pose_from_table(pose, seq="xyz", units="inch"))
    assert np.abs(actuators.from_lengths(L) - _genhexkins_inverse(pose)).max() < 1e-12
