"""Read the closure geometry of a hexapod from its Pinocchio model.

The forward-kinematics solver works on the few numbers that the closed loops
actually constrain: for leg ``i`` the base anchor ``a_i`` (centre of the
universal joint, base frame), the platform anchor ``b_i`` (centre of the
spherical joint, platform frame) and the offset between the prismatic joint
value and the anchor-to-anchor distance. All of them are read from the model's
joint placements and frames, so the solver and the model cannot disagree.

Why a distance is enough: every joint of a leg chain before its prismatic
joint is a revolute joint whose origin sits at ``a_i``, so the leg tip, seen
from ``a_i`` in the last revolute frame, is ``c + q e`` (``q`` the prismatic
value, ``e`` its unit axis, ``c ∥ e``) whatever the passive angles are. The
spherical closure ``tip_i = b_i`` is then exactly ``|p + R b_i - a_i| = q + c·e``;
the passive angles are eliminated, not approximated.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from kinematics.errors import GeometryError

#: Default closure pairs ``(leg tip frame, platform anchor frame)``, legs 1..6.
DEFAULT_CLOSURES: tuple[tuple[str, str], ...] = tuple(
    (f"leg{i}_rod", f"platform_anchor{i}") for i in range(1, 7)
)

#: Tolerance [m] for "the joint origins coincide / the tip lies on the slide axis".
PLACEMENT_TOL = 1e-9

_PRISMATIC = ("JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned")


def anchor_length_scale(base_anchors: np.ndarray, platform_anchors: np.ndarray) -> float:
    """Length scale of a hexapod [its length unit]: the mean anchor radius of base and platform.

    ``(mean_i |a_i - mean(a)| + mean_i |b_i - mean(b)|) / 2``. Every tolerance of the
    solvers is a multiple of it, so that a machine described in mm behaves as the same
    machine in m. Shared joints (3-3, 6-3 layouts) do not change it.
    """
    a = np.asarray(base_anchors, dtype=float).reshape(-1, 3)
    b = np.asarray(platform_anchors, dtype=float).reshape(-1, 3)
    radius = [float(np.linalg.norm(x - x.mean(axis=0), axis=1).mean()) for x in (a, b)]
    scale = 0.5 * (radius[0] + radius[1])
    if not (np.isfinite(scale) and scale > 0):
        raise GeometryError(
            f"anchors: mean anchor radius {scale!r}; expected > 0 (all anchors coincide)"
        )
    return scale


@dataclass(frozen=True)
class ModelAnchors:
    """Closure geometry of a 6-strut hexapod, as read from a Pinocchio model.

    Attributes
    ----------
    base_anchors : (6, 3) array
        Universal-joint centres ``a_i`` in the base frame [m].
    platform_anchors : (6, 3) array
        Spherical-joint centres ``b_i`` in the platform frame [m].
    length_offset : (6,) array
        Anchor distance minus prismatic joint value [m] (0 when the joint value is the length).
    length_min, length_max : (6,) arrays
        Stroke limits of the anchor-to-anchor strut length [m].
    T_platform_tcp : (7,) array
        XYZQUAT of the TCP frame in the platform frame (identity if the model has none).
    """

    base_anchors: np.ndarray
    platform_anchors: np.ndarray
    length_offset: np.ndarray
    length_min: np.ndarray
    length_max: np.ndarray
    T_platform_tcp: np.ndarray

    def __post_init__(self) -> None:
        for name, shape in (
            ("base_anchors", (6, 3)),
            ("platform_anchors", (6, 3)),
            ("length_offset", (6,)),
            ("length_min", (6,)),
            ("length_max", (6,)),
            ("T_platform_tcp", (7,)),
        ):
            arr = np.array(getattr(self, name), dtype=float)
            if arr.shape != shape:
                raise GeometryError(f"{name}: shape {arr.shape}; expected {shape}")
            if not np.all(np.isfinite(arr)):
                raise GeometryError(f"{name}: non-finite entry; expected finite values in m")
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        bad = np.flatnonzero(~(self.length_min < self.length_max))
        if bad.size:
            i = int(bad[0])
            raise GeometryError(
                f"length_min[{i}] = {self.length_min[i]:.6g} m: must be below "
                f"length_max[{i}] = {self.length_max[i]:.6g} m"
            )

    @property
    def length_scale(self) -> float:
        """The machine's length scale, see :func:`anchor_length_scale` [m or the model's unit]."""
        return anchor_length_scale(self.base_anchors, self.platform_anchors)

    @classmethod
    def from_arrays(
        cls,
        base_anchors: np.ndarray,
        platform_anchors: np.ndarray,
        length_min: float | np.ndarray = 0.0,
        length_max: float | np.ndarray = np.inf,
    ) -> ModelAnchors:
        """Anchors given directly (literature geometries, tests); offsets zero, TCP = platform.

        ``length_max`` may be ``inf`` (no upper stroke limit); it is stored as 1e300 m.
        """
        lo = np.broadcast_to(np.asarray(length_min, dtype=float), (6,))
        hi = np.minimum(np.broadcast_to(np.asarray(length_max, dtype=float), (6,)), 1e300)
        return cls(
            np.asarray(base_anchors, dtype=float),
            np.asarray(platform_anchors, dtype=float),
            np.zeros(6),
            lo.copy(),
            hi.copy(),
            np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]),
        )


def _frame_id(model: pin.Model, name: str) -> int:
    if not model.existFrame(name):
        raise GeometryError(f"frame {name!r}: not in model {model.name!r}")
    return model.getFrameId(name)


def read_model_anchors(
    model: pin.Model,
    closures: Sequence[tuple[str, str]] = DEFAULT_CLOSURES,
    *,
    platform_joint: str = "platform_joint",
    tcp_frame: str = "tcp",
) -> ModelAnchors:
    """Extract the closure geometry of a hexapod from a Pinocchio model.

    Parameters
    ----------
    model : pinocchio.Model
        Tree model: a free-flyer ``platform_joint`` (q = XYZQUAT of T_base_platform)
        and six leg chains (revolute joints at the base anchor, then one prismatic joint).
    closures : six (leg_frame, platform_frame) name pairs
        Closure ``i`` joins the origin of ``leg_frame`` (leg tip) to that of ``platform_frame``.
    platform_joint, tcp_frame : str
        Names of the platform's free-flyer joint and of the TCP frame (optional in the model).

    Returns
    -------
    ModelAnchors
        Base anchors from the leg chains' first joint placements, platform anchors from the
        platform frames, stroke from the prismatic joints' position limits.

    Raises
    ------
    GeometryError
        A name is missing, or a leg chain does not reduce to an anchor-to-anchor distance.
    """
    if len(closures) != 6:
        raise GeometryError(f"closures: {len(closures)} pairs; expected 6")
    if not model.existJointName(platform_joint):
        raise GeometryError(f"joint {platform_joint!r}: not in model {model.name!r}")
    jp = model.getJointId(platform_joint)
    if model.joints[jp].shortname() != "JointModelFreeFlyer":
        raise GeometryError(
            f"joint {platform_joint!r}: type {model.joints[jp].shortname()}; expected a free flyer"
        )
    if not model.jointPlacements[jp].isIdentity(1e-12) or model.parents[jp] != 0:
        raise GeometryError(
            f"joint {platform_joint!r}: must hang from the base with an identity placement, "
            "so that its configuration is T_base_platform"
        )
    data = model.createData()
    q = pin.neutral(model)
    pin.framesForwardKinematics(model, data, q)
    T_base_platform = data.oMi[jp]  # identity at the neutral configuration

    base, plat, offset = np.zeros((6, 3)), np.zeros((6, 3)), np.zeros(6)
    lo, hi = np.zeros(6), np.zeros(6)
    for i, (leg_frame, plat_frame) in enumerate(closures):
        fid_tip = _frame_id(model, leg_frame)
        fid_plat = _frame_id(model, plat_frame)
        chain = list(model.supports[model.frames[fid_tip].parentJoint])[1:]
        if jp in chain:
            raise GeometryError(f"frame {leg_frame!r}: its chain passes through the platform")
        if len(chain) < 2 or model.joints[chain[-1]].shortname() not in _PRISMATIC:
            raise GeometryError(
                f"frame {leg_frame!r}: leg chain must end in a prismatic joint "
                f"(got {[model.names[j] for j in chain]})"
            )
        a = data.oMi[chain[0]].translation.copy()
        for j in chain[:-1]:
            kind = model.joints[j].shortname()
            dist = float(np.linalg.norm(data.oMi[j].translation - a))
            if not kind.startswith("JointModelR"):
                raise GeometryError(f"joint {model.names[j]!r}: type {kind}; expected revolute")
            if dist > PLACEMENT_TOL:
                raise GeometryError(
                    f"joint {model.names[j]!r}: origin {dist:.3g} m from the base anchor; "
                    f"expected <= {PLACEMENT_TOL:g} m (intersecting universal-joint axes)"
                )
        slide = chain[-1]
        iq = model.idx_qs[slide]
        # tip seen from the anchor at two slide values gives the axis and the offset
        rel = []
        for qs in (0.0, 1.0):
            qq = q.copy()
            qq[iq] = qs
            pin.framesForwardKinematics(model, data, qq)
            rel.append(data.oMf[fid_tip].translation - a)
        axis = rel[1] - rel[0]
        if abs(np.linalg.norm(axis) - 1.0) > PLACEMENT_TOL:
            raise GeometryError(f"joint {model.names[slide]!r}: axis is not a unit translation")
        off = float(rel[0] @ axis)
        if np.linalg.norm(rel[0] - off * axis) > PLACEMENT_TOL:
            raise GeometryError(
                f"frame {leg_frame!r}: leg tip is off the prismatic axis through the base anchor"
            )
        pin.framesForwardKinematics(model, data, q)
        base[i] = a
        plat[i] = (T_base_platform.inverse() * data.oMf[fid_plat]).translation
        if model.frames[fid_plat].parentJoint != jp:
            raise GeometryError(f"frame {plat_frame!r}: not attached to {platform_joint!r}")
        offset[i] = off
        lo[i] = model.lowerPositionLimit[iq] + off
        hi[i] = model.upperPositionLimit[iq] + off
    tcp = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0])
    if model.existFrame(tcp_frame):
        fid = model.getFrameId(tcp_frame)
        tcp = pin.SE3ToXYZQUAT(T_base_platform.inverse() * data.oMf[fid])
    return ModelAnchors(base, plat, offset, np.minimum(lo, 1e300), np.minimum(hi, 1e300), tcp)


def frame_in_platform(model: pin.Model, frame: str, *, platform_joint: str = "platform_joint") -> np.ndarray:
    """``T_platform_frame`` (7,) XYZQUAT of a model frame fixed to the platform (a TCP, a pivot).

    For :func:`kinematics.frames.solve_frame`. Raises ``GeometryError`` if the frame is missing or
    does not move with the platform joint.
    """
    fid = _frame_id(model, frame)
    if not model.existJointName(platform_joint):
        raise GeometryError(f"joint {platform_joint!r}: not in model {model.name!r}")
    jp = model.getJointId(platform_joint)
    if model.frames[fid].parentJoint != jp:
        raise GeometryError(f"frame {frame!r}: not attached to {platform_joint!r}")
    data = model.createData()
    pin.framesForwardKinematics(model, data, pin.neutral(model))
    return pin.SE3ToXYZQUAT(data.oMi[jp].inverse() * data.oMf[fid])


def minimal_model(
    base_anchors: np.ndarray,
    platform_anchors: np.ndarray,
    length_min: float | np.ndarray = 0.0,
    length_max: float | np.ndarray = np.inf,
    T_platform_tcp: pin.SE3 | None = None,
    *,
    length_offset: float | np.ndarray = 0.0,
) -> pin.Model:
    """A kinematic-only Pinocchio model of a hexapod (6-6, 6-3 or 3-3), with this project's names.

    For literature geometries and tests, where no URDF exists: free-flyer ``platform_joint``,
    legs ``leg{i}_u1`` (RX at ``a_i``), ``leg{i}_u2`` (RY), ``leg{i}_slide`` (PZ), frames
    ``leg{i}_rod``, ``platform_anchor{i}`` and ``tcp``. Inertias are nominal. Anchors may be
    shared by two legs.

    Parameters
    ----------
    base_anchors, platform_anchors : (6, 3) arrays
        Joint centres in the base and platform frames [m, or any one length unit].
    length_min, length_max : float or (6,) arrays
        Stroke of the anchor-to-anchor length (default: unlimited above).
    T_platform_tcp : pinocchio.SE3, optional
        TCP frame in the platform frame (default identity).
    length_offset : float or (6,) array
        Anchor-to-anchor length minus the slide joint value (:attr:`ModelAnchors.length_offset`):
        the slide's value is then ``L - length_offset``, e.g. a length change from a neutral length.
    """
    base_anchors = np.asarray(base_anchors, dtype=float).reshape(6, 3)
    platform_anchors = np.asarray(platform_anchors, dtype=float).reshape(6, 3)
    offset = np.broadcast_to(np.asarray(length_offset, dtype=float), (6,))
    lo = np.broadcast_to(np.asarray(length_min, dtype=float), (6,)) - offset
    hi = np.broadcast_to(np.asarray(length_max, dtype=float), (6,)) - offset
    model = pin.Model()
    model.name = "hexapod_minimal"
    inertia = pin.Inertia(1.0, np.zeros(3), np.eye(3) * 1e-2)
    jp = model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "platform_joint")
    model.appendBodyToJoint(jp, inertia, pin.SE3.Identity())
    for i in range(6):
        u1 = model.addJoint(
            0, pin.JointModelRX(), pin.SE3(np.eye(3), base_anchors[i]), f"leg{i + 1}_u1"
        )
        u2 = model.addJoint(u1, pin.JointModelRY(), pin.SE3.Identity(), f"leg{i + 1}_u2")
        big = np.array([1e3])
        # the slide starts `offset` along its axis, so the tip sits at (q + offset) e from a_i
        s = model.addJoint(
            u2, pin.JointModelPZ(), pin.SE3(np.eye(3), np.array([0.0, 0.0, offset[i]])),
            f"leg{i + 1}_slide", big, big, np.array([lo[i]]), np.array([hi[i]]),
        )
        for j in (u1, u2, s):
            model.appendBodyToJoint(j, inertia, pin.SE3.Identity())
        model.addFrame(pin.Frame(f"leg{i + 1}_rod", s, pin.SE3.Identity(), pin.FrameType.OP_FRAME))
        model.addFrame(
            pin.Frame(
                f"platform_anchor{i + 1}", jp, pin.SE3(np.eye(3), platform_anchors[i]),
                pin.FrameType.OP_FRAME,
            )
        )
    tcp = T_platform_tcp if T_platform_tcp is not None else pin.SE3.Identity()
    model.addFrame(pin.Frame("tcp", jp, tcp, pin.FrameType.OP_FRAME))
    return model
