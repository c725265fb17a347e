"""Geometries from the tables machine builders publish, each in its own convention.

- :func:`from_genhexkins`: LinuxCNC's ``genhexkins`` joint lists. Its HAL parameters
  ``genhexkins.base.N.{x,y,z}`` are the base joints in world (base) coordinates and
  ``genhexkins.platform.N.{x,y,z}`` the platform joints in platform coordinates (its C
  source calls them ``b[i]`` and ``a[i]``, the other way round from this project); poses
  are ``X Y Z A B C`` with A, B, C roll, pitch, yaw in degrees about the fixed x, y, z
  axes (``pmRpyMatConvert``: ``R = Rz(C) Ry(B) Rx(A)``, scipy's ``"xyz"``); the joint
  values are the strut lengths; machine units are those of the configuration (mm or inch).
- :func:`from_neutral_positions`: both ends of each strut in base coordinates at the
  neutral pose, and a pivot (Rubin Observatory's ``SimpleHexapod``: ``base_positions``,
  ``mirror_positions``, ``pivot``, lengths in µm). The platform frame is put at the pivot
  with axes parallel to the base, so ``T_base_platform`` is the pivot's pose.

Both return a :class:`hexapod.geometry.HexapodGeometry` in m; docs/kinematics.md works an
example of each.
"""

from __future__ import annotations

import numpy as np

from hexapod.geometry import HexapodGeometry
from kinematics.errors import GeometryError
from kinematics.euler import from_euler
from kinematics.inverse import strut_lengths

#: LinuxCNC's rotation convention for A, B, C: about fixed x, y, z (roll, pitch, yaw).
GENHEXKINS_EULER = "xyz"


def _table(values: np.ndarray, name: str) -> np.ndarray:
    arr = np.asarray(values, dtype=float)
    if arr.shape != (6, 3):
        raise GeometryError(f"{name}: shape {arr.shape}; expected six joints (6, 3)")
    return arr


def from_genhexkins(
    base_joints: np.ndarray,
    platform_joints: np.ndarray,
    *,
    units: str,
    stroke: tuple[float, float],
    home_xyzabc: np.ndarray,
    base_cone: float,
    platform_cone: float,
    tcp_offset: np.ndarray | None = None,
    degrees: bool = True,
) -> HexapodGeometry:
    """A geometry from LinuxCNC ``genhexkins`` joint lists (see the module docstring).

    Parameters
    ----------
    base_joints, platform_joints : (6, 3) arrays
        ``genhexkins.base.N`` (base frame) and ``genhexkins.platform.N`` (platform frame),
        N = 0..5 in machine ``units``.
    units : str
        Machine length unit (``"mm"``, ``"inch"``, ``"m"``).
    stroke : (float, float)
        Joint (strut length) limits in ``units``.
    home_xyzabc : (6,) array
        Home pose ``X Y Z`` [units] and ``A B C`` [deg], LinuxCNC's convention.
    base_cone, platform_cone : float
        Joint cone half-angles [deg unless ``degrees=False``].
    tcp_offset : (3,) array, optional
        Tool point in platform coordinates [units] (default: the platform origin).
    """
    home = np.asarray(home_xyzabc, dtype=float)
    if home.shape != (6,):
        raise GeometryError(f"home_xyzabc: shape {home.shape}; expected (6,) X Y Z A B C")
    tcp = None if tcp_offset is None else from_euler("xyz", np.zeros(3), np.asarray(tcp_offset))
    return HexapodGeometry.from_arrays(
        _table(base_joints, "base_joints"), _table(platform_joints, "platform_joints"),
        stroke=stroke, home_pose=from_euler(GENHEXKINS_EULER, home[3:], home[:3], degrees=True),
        base_cone=base_cone, platform_cone=platform_cone, tcp_offset=tcp, degrees=degrees,
        units=units,
    )


def from_neutral_positions(
    base_positions: np.ndarray,
    platform_positions: np.ndarray,
    pivot: np.ndarray,
    *,
    units: str,
    base_cone: float,
    platform_cone: float,
    stroke: tuple[float, float] | None = None,
    relative_stroke: tuple[float, float] | None = None,
    degrees: bool = True,
) -> HexapodGeometry:
    """A geometry from both strut ends in base coordinates at the neutral pose, and a pivot.

    Parameters
    ----------
    base_positions, platform_positions : (6, 3) arrays
        Base and platform ends of each strut, base frame, neutral pose [units].
    pivot : (3,) array
        The commanded point at the neutral pose, base frame [units]; it becomes the
        platform origin (axes parallel to the base), so ``home_pose`` is a translation.
    units : str
        Length unit of the tables (``"um"`` for Rubin's hexapods).
    stroke, relative_stroke : (float, float)
        Length limits [units], absolute or relative to the neutral lengths (one of them).
    base_cone, platform_cone : float
        Joint cone half-angles [deg unless ``degrees=False``].
    """
    a = _table(base_positions, "base_positions")
    m = _table(platform_positions, "platform_positions")
    c = np.asarray(pivot, dtype=float).reshape(3)
    home = np.array([*c, 0.0, 0.0, 0.0, 1.0])
    if (stroke is None) == (relative_stroke is None):
        raise GeometryError("stroke, relative_stroke: give exactly one")
    if relative_stroke is not None:
        neutral = strut_lengths(a, m - c, home)
        stroke = (neutral.min() + relative_stroke[0], neutral.max() + relative_stroke[1])
    return HexapodGeometry.from_arrays(
        a, m - c, stroke=stroke, home_pose=home, base_cone=base_cone,
        platform_cone=platform_cone, degrees=degrees, units=units,
    )
