"""Parametric geometry of a six-strut Stewart-Gough hexapod (an immutable description).

Leg ``i`` (1..6, index ``i-1``) joins base anchor ``a_i`` (base frame) to
platform anchor ``b_i`` (platform frame). Two legs may share a joint centre, so the
6-6, 6-3, 3-6 and 3-3 layouts are all described the same way (:attr:`HexapodGeometry.layout`).
The home pose ``T_base_home`` and the tool offset ``T_platform_tcp`` (the TCP, or the
pivot a positioning hexapod is commanded by) complete the description. Nothing here
mutates: derived quantities are computed on demand. Lengths are in m; the constructors
that read user tables take ``units=`` (:mod:`hexapod.units`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from hexapod.joint_layout import check_anchor_layout, joint_groups
from hexapod.units import length_factor
from kinematics import (
    StrutLimits,
    as_xyzquat,
    ik_jacobian,
    singularity_measures,
    strut_directions,
    strut_lengths,
    xyzquat_to_se3,
)
from kinematics.errors import GeometryError
from kinematics.model_anchors import anchor_length_scale

#: A home pose whose dimensionless IK Jacobian is worse conditioned than this is called singular.
MAX_HOME_CONDITION = 1e4
#: Joint types of a leg: universal at the base and spherical at the platform, or spherical at both
#: (the strut then spins freely about its own axis, a passive motion that no length sees).
JOINT_TYPES = ("US", "SS")


def _readonly(values: Any, shape: tuple[int, ...], name: str) -> np.ndarray:
    arr = np.array(values, dtype=float)
    if arr.shape != shape:
        raise GeometryError(f"{name}: expected shape {shape}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise GeometryError(f"{name}: non-finite value; expected finite numbers")
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class HexapodGeometry:
    """Immutable description of a six-strut hexapod (6-6, 6-3, 3-6 or 3-3 layout).

    Attributes
    ----------
    base_anchors : ndarray, shape (6, 3)
        Base joint centres ``a_i`` in the base frame [m].
    platform_anchors : ndarray, shape (6, 3)
        Platform joint centres ``b_i`` in the platform frame [m].
    length_min, length_max : float
        Strut stroke, joint centre to joint centre [m].
    base_cone_rad, platform_cone_rad : float
        Half-angle of each passive joint's cone about its home strut direction [rad].
    home_pose : ndarray, shape (7,)
        ``T_base_home`` as XYZQUAT.
    tcp_offset : ndarray, shape (7,)
        ``T_platform_tcp`` as XYZQUAT (the TCP, or the user's pivot).
    length_offset : ndarray, shape (6,)
        Anchor-to-anchor length minus the actuator (prismatic joint) value [m]; default zero:
        the joint value is the length. See :attr:`kinematics.ModelAnchors.length_offset`.
    joint_types : str
        ``"US"`` (universal at the base, spherical at the platform: the strut cannot spin)
        or ``"SS"`` (spherical at both ends: the model gets a third base revolute about the
        strut axis, a passive spin the lengths never see).
    """

    base_anchors: np.ndarray
    platform_anchors: np.ndarray
    length_min: float
    length_max: float
    base_cone_rad: float
    platform_cone_rad: float
    home_pose: np.ndarray
    tcp_offset: np.ndarray
    length_offset: np.ndarray | None = None
    joint_types: str = "US"

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "base_anchors", _readonly(self.base_anchors, (6, 3), "base_anchors"))
        set_(self, "platform_anchors", _readonly(self.platform_anchors, (6, 3), "platform_anchors"))
        for name in ("home_pose", "tcp_offset"):
            try:
                pose = as_xyzquat(np.asarray(getattr(self, name), dtype=float))
            except Exception as exc:
                raise GeometryError(f"{name}: {exc}") from None
            set_(self, name, _readonly(pose, (7,), name))
        offset = np.zeros(6) if self.length_offset is None else self.length_offset
        set_(self, "length_offset", _readonly(np.broadcast_to(offset, (6,)), (6,), "length_offset"))
        if self.joint_types not in JOINT_TYPES:
            raise GeometryError(f"joint_types: {self.joint_types!r}; expected one of {JOINT_TYPES}")
        scale = self.length_scale
        check_anchor_layout(self.base_anchors, "base_anchors", scale)
        check_anchor_layout(self.platform_anchors, "platform_anchors", scale)
        if not (self.length_min > 0 and self.length_max > self.length_min):
            raise GeometryError(
                f"length_min, length_max: ({self.length_min!r}, {self.length_max!r}) m; "
                "expected 0 < length_min < length_max"
            )
        home = self.home_lengths
        for leg, length in enumerate(home, start=1):
            if not (self.length_min < length < self.length_max):
                raise GeometryError(
                    f"home_pose: leg {leg} length {length:.6g} m outside the stroke "
                    f"[{self.length_min:.6g}, {self.length_max:.6g}] m"
                )
        condition, _ = singularity_measures(self.home_jacobian, scale)
        if not condition < MAX_HOME_CONDITION:
            raise GeometryError(
                f"home_pose: IK Jacobian condition number {condition:.3g} >= {MAX_HOME_CONDITION:g}; "
                "the layout is singular at home"
            )
        self.limits  # noqa: B018 - validates the cone limits

    # ------------------------------------------------------------------ constructors
    @classmethod
    def symmetric(
        cls,
        *,
        base_radius: float,
        platform_radius: float,
        base_pair_angle: float,
        platform_pair_angle: float,
        home_height: float,
        length_min: float,
        length_max: float,
        base_cone: float,
        platform_cone: float,
        tcp_offset: tuple[float, float, float] = (0.0, 0.0, 0.0),
        degrees: bool = False,
        units: str = "m",
        joint_types: str = "US",
    ) -> HexapodGeometry:
        """The usual symmetric layout: anchors in three pairs on two circles.

        Base pairs sit at 0°, 120°, 240° ± ``base_pair_angle``/2; platform pairs at
        60°, 180°, 300° ± ``platform_pair_angle``/2, so that each leg joins a base
        anchor to the nearer anchor of the neighbouring platform pair. A pair angle of
        zero makes the pair one shared joint: ``platform_pair_angle=0`` gives a 6-3
        machine, both zero the 3-3 (octahedral) one. Radii, height, stroke and TCP
        offset (a translation in the platform frame) in ``units`` (default m); angles
        in rad unless ``degrees=True``.
        """
        k = length_factor(units)
        base_radius, platform_radius, home_height = (
            k * base_radius, k * platform_radius, k * home_height)
        length_min, length_max = k * length_min, k * length_max
        tcp_offset = tuple(k * float(t) for t in tcp_offset)
        scale = math.pi / 180 if degrees else 1.0
        ab, ap = base_pair_angle * scale, platform_pair_angle * scale
        base_angles, platform_angles = [], []
        for k in range(3):
            centre = 2 * math.pi * k / 3
            base_angles += [centre - ab / 2, centre + ab / 2]
            platform_angles += [centre - math.pi / 3 + ap / 2, centre + math.pi / 3 - ap / 2]

        def circle(radius: float, angles: list[float]) -> np.ndarray:
            xy = np.array([[radius * math.cos(t), radius * math.sin(t), 0.0] for t in angles])
            # sin(pi) is 1.2e-16, not 0: snap such round-off so the URDF (which writes |x| <
            # 1e-15 as 0) and the model read back from it hold the very same anchors
            return np.where(np.abs(xy) < 1e-14 * radius, 0.0, xy)

        return cls(
            base_anchors=circle(base_radius, base_angles),
            platform_anchors=circle(platform_radius, platform_angles),
            length_min=length_min,
            length_max=length_max,
            base_cone_rad=base_cone * scale,
            platform_cone_rad=platform_cone * scale,
            home_pose=np.array([0.0, 0.0, home_height, 0.0, 0.0, 0.0, 1.0]),
            tcp_offset=np.array([*tcp_offset, 0.0, 0.0, 0.0, 1.0]),
            joint_types=joint_types,
        )

    @classmethod
    def from_arrays(
        cls,
        base_anchors: np.ndarray,
        platform_anchors: np.ndarray,
        *,
        stroke: tuple[float, float],
        home_pose: np.ndarray | pin.SE3,
        base_cone: float,
        platform_cone: float,
        tcp_offset: np.ndarray | pin.SE3 | None = None,
        degrees: bool = False,
        units: str = "m",
        length_offset: float | np.ndarray = 0.0,
        joint_types: str = "US",
    ) -> HexapodGeometry:
        """A geometry from explicit anchor tables ``(6, 3)``, stroke ``(L_min, L_max)`` and poses.

        Anchors, stroke, length offsets and the translations of ``home_pose`` and
        ``tcp_offset`` (SE3 or XYZQUAT) are in ``units`` (``"m"``, ``"mm"``, ``"um"``,
        ``"inch"``); cone half-angles in rad unless ``degrees=True``. Rows of a table may
        repeat (a joint shared by two legs).
        """
        k = length_factor(units)
        scale = math.pi / 180 if degrees else 1.0
        identity = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0])

        def pose_m(pose: np.ndarray | pin.SE3, name: str) -> np.ndarray:
            try:
                x = np.array(as_xyzquat(pose), dtype=float)
            except Exception as exc:
                raise GeometryError(f"{name}: {exc}") from None
            x[:3] *= k
            return x

        return cls(
            base_anchors=k * np.asarray(base_anchors, dtype=float),
            platform_anchors=k * np.asarray(platform_anchors, dtype=float),
            length_min=k * float(stroke[0]),
            length_max=k * float(stroke[1]),
            base_cone_rad=base_cone * scale,
            platform_cone_rad=platform_cone * scale,
            home_pose=pose_m(home_pose, "home_pose"),
            tcp_offset=identity if tcp_offset is None else pose_m(tcp_offset, "tcp_offset"),
            length_offset=k * np.broadcast_to(np.asarray(length_offset, dtype=float), (6,)),
            joint_types=joint_types,
        )

    @classmethod
    def default(cls) -> HexapodGeometry:
        """The default machine-tool-scale hexapod (docs/geometry.md explains each number)."""
        return cls.symmetric(**DEFAULT_SYMMETRIC, degrees=True)

    # ------------------------------------------------------------------ TOML round trip
    def to_dict(self) -> dict[str, Any]:
        """Plain-data form for the ``[geometry]`` table of the TOML config (m, degrees)."""
        return {
            "base_anchors": self.base_anchors.tolist(),
            "platform_anchors": self.platform_anchors.tolist(),
            "stroke": [self.length_min, self.length_max],
            "base_cone_deg": math.degrees(self.base_cone_rad),
            "platform_cone_deg": math.degrees(self.platform_cone_rad),
            "home_pose": self.home_pose.tolist(),
            "tcp_offset": self.tcp_offset.tolist(),
        } | self._optional_dict()

    def _optional_dict(self) -> dict[str, Any]:
        # written only when set, so that existing machine files stay byte-identical
        extra: dict[str, Any] = {}
        if np.any(self.length_offset != 0):
            extra["length_offset"] = self.length_offset.tolist()
        if self.joint_types != "US":
            extra["joint_types"] = self.joint_types
        return extra

    @classmethod
    def from_dict(cls, table: Mapping[str, Any]) -> HexapodGeometry:
        """Inverse of :meth:`to_dict`; a table with ``symmetric = {...}`` uses :meth:`symmetric` (degrees).

        An optional ``units = "mm"`` (or ``"um"``, ``"inch"``) key gives the length unit of
        the table's anchors, stroke, offsets and pose translations (default m).
        """
        if "symmetric" in table:
            extra = set(table) - {"symmetric"}
            if extra:
                raise GeometryError(f"geometry: unexpected keys {sorted(extra)} beside 'symmetric'")
            params = dict(table["symmetric"])
            unknown = set(params) - set(DEFAULT_SYMMETRIC) - {"units", "joint_types"}
            if unknown:
                raise GeometryError(
                    f"geometry.symmetric: unknown keys {sorted(unknown)}; "
                    f"expected {sorted(DEFAULT_SYMMETRIC)}"
                )
            return cls.symmetric(**{**DEFAULT_SYMMETRIC, **params}, degrees=True)
        required = {
            "base_anchors",
            "platform_anchors",
            "stroke",
            "base_cone_deg",
            "platform_cone_deg",
            "home_pose",
        }
        missing = required - set(table)
        if missing:
            raise GeometryError(f"geometry: missing keys {sorted(missing)}")
        unknown = set(table) - required - {"tcp_offset", "length_offset", "joint_types", "units"}
        if unknown:
            raise GeometryError(f"geometry: unknown keys {sorted(unknown)}")
        return cls.from_arrays(
            np.asarray(table["base_anchors"]),
            np.asarray(table["platform_anchors"]),
            stroke=tuple(table["stroke"]),
            home_pose=np.asarray(table["home_pose"], dtype=float),
            base_cone=float(table["base_cone_deg"]),
            platform_cone=float(table["platform_cone_deg"]),
            tcp_offset=np.asarray(table.get("tcp_offset", [0, 0, 0, 0, 0, 0, 1]), dtype=float),
            degrees=True,
            units=str(table.get("units", "m")),
            length_offset=np.asarray(table.get("length_offset", 0.0), dtype=float),
            joint_types=str(table.get("joint_types", "US")),
        )

    # ------------------------------------------------------------------ derived
    @property
    def T_base_home(self) -> pin.SE3:
        """Home pose of the platform in the base frame."""
        return xyzquat_to_se3(self.home_pose)

    @property
    def T_platform_tcp(self) -> pin.SE3:
        """Tool centre point in the platform frame."""
        return xyzquat_to_se3(self.tcp_offset)

    @property
    def home_lengths(self) -> np.ndarray:
        """Strut lengths at home, shape (6,) [m]."""
        return strut_lengths(self.base_anchors, self.platform_anchors, self.home_pose)

    @property
    def home_jacobian(self) -> np.ndarray:
        """IK Jacobian ``dL/dxi`` at home, shape (6, 6)."""
        return ik_jacobian(self.base_anchors, self.platform_anchors, self.home_pose)

    @property
    def length_scale(self) -> float:
        """Mean anchor radius of base and platform [m], the scale of every relative tolerance."""
        return anchor_length_scale(self.base_anchors, self.platform_anchors)

    @property
    def layout(self) -> str:
        """``"6-6"``, ``"6-3"``, ``"3-6"``, ``"3-3"``...: distinct base joints - distinct platform joints."""
        n_base = len(joint_groups(self.base_anchors, self.length_scale))
        n_platform = len(joint_groups(self.platform_anchors, self.length_scale))
        return f"{n_base}-{n_platform}"

    @property
    def stroke(self) -> float:
        """Usable stroke ``length_max - length_min`` [m]."""
        return self.length_max - self.length_min

    @property
    def limits(self) -> StrutLimits:
        """Stroke and joint-cone limits, with the cone axes along the home strut directions."""
        u = strut_directions(self.base_anchors, self.platform_anchors, self.home_pose)
        R_home = self.T_base_home.rotation
        return StrutLimits(
            length_min=self.length_min,
            length_max=self.length_max,
            base_cone_rad=self.base_cone_rad,
            platform_cone_rad=self.platform_cone_rad,
            base_axes=u,
            platform_axes=u @ R_home,  # rows R_home^T u_i
        )


#: Parameters of the default machine (lengths in m, angles in degrees); see docs/geometry.md.
DEFAULT_SYMMETRIC: dict[str, Any] = {
    "base_radius": 0.60,
    "platform_radius": 0.35,
    "base_pair_angle": 20.0,
    "platform_pair_angle": 20.0,
    "home_height": 1.00,
    "length_min": 0.80,
    "length_max": 1.40,
    "base_cone": 30.0,
    "platform_cone": 40.0,
    "tcp_offset": (0.0, 0.0, 0.10),
}
