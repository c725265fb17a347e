"""Cross-check against Rubin Observatory's hexapod model, in its own units and conventions.

Source: ``lsst-ts/ts_mthexapod``, ``python/lsst/ts/mthexapod/simple_hexapod.py``
(``SimpleHexapod.make_zigzag_model``, ``compute_mirror_positions``,
``compute_actuator_lengths``) and the cases of ``tests/test_simple_hexapod.py``
(``test_move_translate``, ``check_move_rotate_about_one_axis``). Its conventions:
lengths in µm, a 3-3 "zig-zag" layout, the mirror (platform) ends given in base
coordinates at the neutral pose, a pivot point, poses ``pos`` (pivot translation from
neutral, µm) and ``xyzrot`` (rotation about x, then y, then z about fixed axes, degrees),
actuator readings as length changes from the neutral lengths.

The reference maths is written out below (``_rubin_relative_lengths``) as that file
states it; the test only feeds its numbers through the public API.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from hexapod.actuators import ActuatorConvention
from hexapod.layouts import from_neutral_positions
from hexapod.units import pose_to_table
from kinematics.forward import ForwardSolver
from kinematics.frames import solve_frame
from kinematics.model_anchors import minimal_model


def _rot(axis: int, angle_rad: float) -> np.ndarray:
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    i, j = (axis + 1) % 3, (axis + 2) % 3
    R = np.eye(3)
    R[i, i], R[i, j], R[j, i], R[j, j] = c, -s, s, c
    return R


def _zigzag(base_radius, mirror_radius, mirror_z, base_angle0):
    """``make_zigzag_model``: base ends of legs (5, 0), (1, 2), (3, 4) share a point."""
    base, mirror = [], []
    for i in range(3):
        angle = math.radians(base_angle0 + 120 * i)
        b = _rot(2, angle) @ np.array([base_radius, 0.0, 0.0])
        m = _rot(2, angle + math.radians(60)) @ np.array([mirror_radius, 0.0, mirror_z])
        base += [b, b]
        mirror += [m, m]
    base = base[1:] + base[:1]
    return np.array(base), np.array(mirror)


def _rubin_relative_lengths(base, mirror, pivot, pos, xyzrot_deg):
    """``compute_mirror_positions`` then ``compute_actuator_lengths(absolute=False)`` [µm]."""
    r = np.radians(xyzrot_deg)
    R = _rot(2, r[2]) @ _rot(1, r[1]) @ _rot(0, r[0])
    moved = (mirror - pivot) @ R.T + pivot + pos
    return np.linalg.norm(moved - base, axis=1) - np.linalg.norm(mirror - base, axis=1)


# (base_radius, mirror_radius, mirror_z, base_angle0, pivot, pos, xyzrot), µm and degrees
CASES = [
    (1.2e6, 2.3e6, 0.81e6, 10, (0.23e6, -4e6, 0.3e6), (500, -3020, 2500), (0, 0, 0)),
    *[(2.1e6, 1.6e6, 1.2e6, -5, (-0.12e6, 0.2e6, -0.3e6), (-400, 300, 1260),
       tuple(np.roll((5.1, 0, 0), axis))) for axis in range(3)],
]


@pytest.mark.parametrize("case", CASES)
def test_rubin_move_through_the_public_api(case):
    base_radius, mirror_radius, mirror_z, angle0, pivot, pos, xyzrot = case
    base, mirror = _zigzag(base_radius, mirror_radius, mirror_z, angle0)
    # Rubin's tests use a ±10 m stroke, "big enough to not be a problem"; a physical
    # anchor-to-anchor length stays positive, so ±100 mm about neutral here
    geometry = from_neutral_positions(
        base, mirror, pivot, units="um", relative_stroke=(-0.1e6, 0.1e6),
        base_cone=60, platform_cone=60,
    )
    assert geometry.layout == "3-3"
    actuators = ActuatorConvention.relative(geometry.home_lengths, units="um")
    readings_um = _rubin_relative_lengths(base, mirror, np.array(pivot), np.array(pos), xyzrot)

    solver = ForwardSolver.from_model(
        minimal_model(geometry.base_anchors, geometry.platform_anchors), home=geometry.home_pose)
    answer = solve_frame(solver, actuators.to_lengths(readings_um), "platform",
                         T_base_reference=geometry.home_pose)
    got = pose_to_table(answer.pose, seq="xyz", units="um", degrees=True)
    # the readings carry ~1e-16 relative round-off of 2e6 µm lengths: 1e-6 µm is far above it
    assert np.abs(got[:3] - pos).max() < 1e-6
    assert np.abs(got[3:] - xyzrot).max() < 1e-9
    # and back: the same readings from the pose, in the reference's units
    again = actuators.from_lengths(
        np.linalg.norm(np.asarray(answer.pose.translation) + geometry.home_pose[:3]
                       + geometry.platform_anchors @ np.asarray(answer.pose.rotation).T
                       - geometry.base_anchors, axis=1))
    assert np.abs(again - readings_um).max() < 1e-6


def test_rubin_model_in_micrometres_converges_from_the_exact_pose():
    # the whole machine in µm, as Rubin's controller holds it: the solver is unit-free
    base, mirror = _zigzag(1.2e6, 2.3e6, 0.81e6, 10)
    pivot = np.array([0.23e6, -4e6, 0.3e6])
    solver = ForwardSolver.from_model(minimal_model(base, mirror - pivot))
    home = np.array([*pivot, 0, 0, 0, 1.0])
    L = np.linalg.norm(mirror - base, axis=1)
    res = solver.solve(L, guess=home)
    assert res.iterations == 0
    assert res.residual <= solver.residual_tol < 1e-5  # µm
    # a guess 1000 µm off still lands on the same pose (was "2e3 m from the guess" before)
    res = solver.solve(L, guess=home + np.array([1000.0, -1000.0, 500.0, 0, 0, 0, 0]))
    assert np.abs(np.asarray(res.pose.translation) - pivot).max() < 1e-6
