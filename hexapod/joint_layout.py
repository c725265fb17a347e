"""Which legs share a joint centre, and whether a joint layout can carry a hexapod at all.

6-3 and 3-3 machines put two legs on one joint centre (or two concentric joints); a
shared centre is recognised within ``SHARED_JOINT_TOL`` length scales. Anything closer
than ``MIN_ANCHOR_SEPARATION`` yet not shared is refused as a likely typo, as are three
legs on one centre and collinear joints. Whether the home pose is singular is the
geometry's own check.
"""

from __future__ import annotations

import numpy as np

from kinematics.errors import GeometryError
from kinematics.model_anchors import anchor_length_scale

#: Anchors closer than this [length scales] are one joint shared by two legs.
SHARED_JOINT_TOL = 1e-9
#: Distinct joints must be at least this far apart [length scales] (else a typo, not a layout).
MIN_ANCHOR_SEPARATION = 1e-3


def joint_groups(anchors: np.ndarray, scale: float | None = None) -> list[list[int]]:
    """Legs (0-based) grouped by shared joint centre: within ``SHARED_JOINT_TOL`` length scales."""
    a = np.asarray(anchors, dtype=float)
    tol = SHARED_JOINT_TOL * (scale if scale is not None else anchor_length_scale(a, a))
    groups: list[list[int]] = []
    for i in range(len(a)):
        for group in groups:
            if np.linalg.norm(a[i] - a[group[0]]) <= tol:
                group.append(i)
                break
        else:
            groups.append([i])
    return groups


def check_anchor_layout(anchors: np.ndarray, name: str, scale: float) -> None:
    """Raise ``GeometryError`` unless ``anchors`` (6, 3) form joints a hexapod can be built on.

    At most two legs per joint centre, distinct centres clearly apart (``scale`` the
    machine's length scale [m]), at least three of them and not on one line.
    """
    groups = joint_groups(anchors, scale)
    crowded = [g for g in groups if len(g) > 2]
    if crowded:
        legs = [i + 1 for i in crowded[0]]
        raise GeometryError(
            f"{name}: legs {legs} share one joint centre; expected at most two legs per joint"
        )
    centres = anchors[[g[0] for g in groups]]
    distance = np.linalg.norm(centres[:, None, :] - centres[None, :, :], axis=-1)
    distance[np.diag_indices(len(centres))] = np.inf
    i, j = np.unravel_index(np.argmin(distance), distance.shape)
    if distance[i, j] < MIN_ANCHOR_SEPARATION * scale:
        raise GeometryError(
            f"{name}: anchors {groups[i][0] + 1} and {groups[j][0] + 1} are {distance[i, j]:.3g} m "
            f"apart; expected either one shared joint (closer than {SHARED_JOINT_TOL:g} x the "
            f"length scale) or distinct joints at least {MIN_ANCHOR_SEPARATION:g} x the length "
            f"scale {scale:.3g} m = {MIN_ANCHOR_SEPARATION * scale:.3g} m apart"
        )
    centred = centres - centres.mean(axis=0)
    singular = np.linalg.svd(centred, compute_uv=False)
    if len(centres) < 3 or singular[1] < 1e-6 * max(singular[0], 1e-12):
        raise GeometryError(
            f"{name}: the {len(centres)} distinct joint centres are collinear; "
            "expected at least three joints in a planar or spatial layout"
        )
