"""The hexapod as a Pinocchio model: kinematic tree, visual geometry and six loop closures.

``Hexapod`` pairs the immutable ``HexapodGeometry`` with the ``pinocchio.Model``
built from its URDF (and the visual/collision ``GeometryModel``). The six
spherical joints at the platform are loop closures, held as Pinocchio
``PointAnchorConstraintModel``s between the tip of each leg (origin of frame
``leg{i}_rod``) and its platform anchor (frame ``platform_anchor{i}``).
"""

from __future__ import annotations

import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from hexapod.errors import ModelError
from hexapod.geometry import HexapodGeometry
from hexapod.urdf_writer import closures_path, write_urdf
from kinematics import (
    as_xyzquat,
    strut_directions,
    strut_lengths,
    universal_joint_angles,
)

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

#: How far the anchors of the URDF may differ from the sidecar's geometry [m].
ANCHOR_TOLERANCE_M = 1e-9
SHIPPED_URDF_NAME = "hexapod.urdf"


def shipped_urdf_path() -> Path:
    """Path of the shipped default URDF, in a source checkout or an installed wheel."""
    here = Path(__file__).resolve().parent
    # A checkout (or editable install) has the top-level urdf/ folder; a wheel carries a copy
    # inside the package (setup.py copies it at build time).
    for candidate in (here.parent / "urdf" / SHIPPED_URDF_NAME, here / "urdf" / SHIPPED_URDF_NAME):
        if candidate.is_file():
            return candidate
    raise ModelError(f"shipped URDF: {SHIPPED_URDF_NAME} not found beside the package or in the wheel")


@dataclass(frozen=True)
class Closure:
    """One loop closure: the origins of ``leg_frame`` and ``platform_frame`` coincide."""

    leg: int
    leg_frame: str
    platform_frame: str


def _read_sidecar(urdf_path: Path) -> tuple[tuple[Closure, ...], HexapodGeometry]:
    sidecar = closures_path(urdf_path)
    if not sidecar.is_file():
        raise ModelError(f"{urdf_path.name}: closure sidecar {sidecar.name} not found beside the URDF")
    try:
        table = tomllib.loads(sidecar.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise ModelError(f"{sidecar.name}: not valid TOML ({exc})") from None
    entries = table.get("closure", [])
    legs = sorted(int(entry.get("leg", -1)) for entry in entries)
    if legs != [1, 2, 3, 4, 5, 6]:
        missing = sorted(set(range(1, 7)) - set(legs))
        raise ModelError(
            f"{sidecar.name}: closure legs {legs}; expected one closure for each leg 1..6"
            + (f" (missing {missing})" if missing else "")
        )
    closures = []
    for entry in sorted(entries, key=lambda e: int(e["leg"])):
        if entry.get("type") != "point":
            raise ModelError(f"{sidecar.name}: closure leg {entry['leg']} type {entry.get('type')!r}; "
                             "expected 'point'")
        closures.append(Closure(int(entry["leg"]), str(entry["frame1"]), str(entry["frame2"])))
    if "geometry" not in table:
        raise ModelError(f"{sidecar.name}: missing [geometry] table")
    return tuple(closures), HexapodGeometry.from_dict(table["geometry"])


class Hexapod:
    """A hexapod: geometry, Pinocchio model, visual model and loop-closure constraints.

    Build it with :meth:`default` (the shipped machine) or :meth:`from_urdf`.
    The object holds descriptions only; solvers keep their own scratch data.
    """

    def __init__(
        self,
        geometry: HexapodGeometry,
        model: pin.Model,
        visual_model: pin.GeometryModel,
        collision_model: pin.GeometryModel,
        closures: tuple[Closure, ...],
        urdf_path: Path | None = None,
    ) -> None:
        self.geometry = geometry
        self.model = model
        self.visual_model = visual_model
        self.collision_model = collision_model
        self.closures = closures
        self.urdf_path = urdf_path
        # The leg frames come from the model's joint placements, so the angles
        # below place the tree exactly as Pinocchio will evaluate it.
        self._leg_rotations = np.array([
            model.jointPlacements[self._joint_id(f"leg{leg}_u1")].rotation for leg in range(1, 7)
        ])
        self._platform_q = self._idx_q("platform_joint", 7)
        self._leg_q = np.array(
            [[self._idx_q(f"leg{leg}_{j}", 1) for j in ("u1", "u2", "slide")] for leg in range(1, 7)]
        )
        self.constraint_models = tuple(self._closure_constraint(c) for c in closures)
        self._check_model_matches_geometry()

    # ------------------------------------------------------------------ constructors
    @classmethod
    def default(cls) -> Hexapod:
        """The shipped default machine (``urdf/hexapod.urdf``)."""
        return cls.from_urdf(shipped_urdf_path())

    @classmethod
    def from_geometry(cls, geometry: HexapodGeometry) -> Hexapod:
        """A hexapod for any geometry: its URDF is generated (as ``hexapod urdf`` would) and loaded.

        Returns the shipped machine when ``geometry`` equals the default one, so
        the shipped URDF stays the single description of the default machine.
        """
        if geometry.to_dict() == HexapodGeometry.default().to_dict():
            return cls.default()
        with tempfile.TemporaryDirectory(prefix="hexapod-urdf-") as folder:
            urdf, _ = write_urdf(geometry, Path(folder) / "hexapod.urdf")
            hexapod = cls.from_urdf(urdf)
        hexapod.urdf_path = None
        return hexapod

    @classmethod
    def from_urdf(cls, path: str | Path) -> Hexapod:
        """Load a hexapod URDF and its ``.closures.toml`` sidecar (written by ``hexapod urdf``)."""
        path = Path(path)
        if not path.is_file():
            raise ModelError(f"urdf: file {str(path)!r} not found")
        closures, geometry = _read_sidecar(path)
        try:
            model, collision, visual = pin.buildModelsFromUrdf(str(path))
        except (RuntimeError, ValueError) as exc:
            raise ModelError(f"{path.name}: Pinocchio could not parse the URDF ({exc})") from None
        return cls(geometry, model, visual, collision, closures, urdf_path=path)

    # ------------------------------------------------------------------ model access
    def _joint_id(self, joint: str) -> int:
        if not self.model.existJointName(joint):
            raise ModelError(f"model: joint {joint!r} not found; a hexapod URDF needs it for every leg")
        return int(self.model.getJointId(joint))

    def _idx_q(self, joint: str, nq: int) -> int:
        jid = self._joint_id(joint)
        if self.model.nqs[jid] != nq:
            raise ModelError(f"model: joint {joint!r} has nq = {self.model.nqs[jid]}; expected {nq}")
        return int(self.model.idx_qs[jid])

    def frame_id(self, name: str) -> int:
        """Index of frame ``name``; ``ModelError`` if the model lacks it."""
        if not self.model.existFrame(name):
            raise ModelError(f"model: frame {name!r} not found")
        return int(self.model.getFrameId(name))

    def _closure_constraint(self, closure: Closure) -> pin.PointAnchorConstraintModel:
        f1 = self.model.frames[self.frame_id(closure.leg_frame)]
        f2 = self.model.frames[self.frame_id(closure.platform_frame)]
        constraint = pin.PointAnchorConstraintModel(
            self.model, f1.parentJoint, f1.placement, f2.parentJoint, f2.placement
        )
        constraint.name = f"closure_leg{closure.leg}"
        return constraint

    def _check_model_matches_geometry(self) -> None:
        for i, closure in enumerate(self.closures):
            u1 = self.model.jointPlacements[self.model.getJointId(f"leg{closure.leg}_u1")]
            anchor = self.model.frames[self.frame_id(closure.platform_frame)].placement
            for what, got, expected in (
                ("base anchor", u1.translation, self.geometry.base_anchors[i]),
                ("platform anchor", anchor.translation, self.geometry.platform_anchors[i]),
            ):
                if np.linalg.norm(got - expected) > ANCHOR_TOLERANCE_M:
                    raise ModelError(
                        f"model: leg {closure.leg} {what} {got} differs from the sidecar geometry "
                        f"{expected} by more than {ANCHOR_TOLERANCE_M} m; regenerate with `hexapod urdf`"
                    )

    # ------------------------------------------------------------------ configuration
    def configuration(self, pose: pin.SE3 | np.ndarray) -> np.ndarray:
        """Full configuration ``q`` (nq,) of the tree for a platform pose ``T_base_platform``.

        The free flyer takes the pose (XYZQUAT); each leg's universal joint
        takes the angles that point it at its platform anchor and its prismatic
        joint the strut length minus the geometry's ``length_offset`` [m] (an S-S leg's
        spin about its axis stays at zero). Reachability is not checked here (see
        :func:`kinematics.check_reachable`).
        """
        x = as_xyzquat(pose)
        if x.shape != (7,):
            raise ModelError(f"pose: expected one pose (7,), got {x.shape}")
        g = self.geometry
        lengths = strut_lengths(g.base_anchors, g.platform_anchors, x)
        angles = universal_joint_angles(
            strut_directions(g.base_anchors, g.platform_anchors, x), self._leg_rotations
        )
        q = pin.neutral(self.model)
        q[self._platform_q:self._platform_q + 7] = x
        q[self._leg_q[:, 0]] = angles[:, 0]
        q[self._leg_q[:, 1]] = angles[:, 1]
        q[self._leg_q[:, 2]] = lengths - g.length_offset
        return q

    def closure_residuals(self, q: np.ndarray) -> np.ndarray:
        """Position residuals ``(6, 3)`` [m] of the six closures at configuration ``q``."""
        data = self.model.createData()
        pin.forwardKinematics(self.model, data, q)
        residuals = []
        for constraint in self.constraint_models:
            cdata = constraint.createData()
            constraint.calc(self.model, data, cdata)
            residuals.append(np.array(cdata.constraint_position_error))
        return np.array(residuals)

    def __repr__(self) -> str:
        source = self.urdf_path.name if self.urdf_path else "memory"
        return f"Hexapod(nq={self.model.nq}, nv={self.model.nv}, urdf={source!r})"
