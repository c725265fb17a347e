"""Trajectory playback: result files in, meshcat animation (time slider) or live stepping out.

A result file (``hexapod.io.read_results``: ``t``, the TCP pose, its six
standard deviations, fused lengths ``l1..l6``, ``flags`` and the full pose
covariance, diagonal for older files) becomes a
:class:`Playback`; an optional reference (a recording's ``ref_*`` columns, or
another result file's pose) is matched to its times by nearest sample. Rows
flagged ``NO_POSE`` carry NaN poses by design: the viewer holds the last good
pose over them and says how many there were. A NaN pose *without* that flag,
or a missing column, is a :class:`~hexapod.errors.DataError` naming the row.

Struts are coloured by the residual ``|l_i - L_i(reference)|`` of the fused
length against the reference pose's inverse kinematics when a reference is
given (the strut-length error), else against the estimated pose (the solver's
residual).
"""

from __future__ import annotations

import os
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import meshcat.animation
import numpy as np
import pinocchio as pin

from estimation.errors import DataError
from hexapod.geometry import HexapodGeometry
from hexapod.io import (
    COVARIANCE_COLUMNS,
    POSE_COLUMNS,
    REFERENCE_COLUMNS,
    STD_COLUMNS,
    PoseFlag,
    read_results,
    read_table,
)
from hexapod.io.results import COVARIANCE_INDICES
from hexapod.viewer import scene
from kinematics import strut_lengths

if TYPE_CHECKING:
    from hexapod.viewer.viewer import Viewer

__all__ = ["Playback", "animate", "frame_indices", "load_playback", "play", "read_reference"]

#: Quaternions written with few digits are renormalised if this close to unit norm.
QUATERNION_READ_TOLERANCE = 1e-3


@dataclass(frozen=True, eq=False)
class Playback:
    """What the viewer plays back, one row per sample.

    Attributes
    ----------
    t : ndarray, shape (N,)
        Sample times [s], increasing.
    poses : ndarray, shape (N, 7)
        Estimated ``T_base_tcp`` XYZQUAT; NaN rows where ``has_pose`` is False.
    has_pose : ndarray, shape (N,)
        Rows with a pose.
    covariances : ndarray, shape (N, 6, 6)
        Pose covariances [m², m·rad, rad²]: the file's full ``c_*`` columns,
        or for an older file the diagonal of its standard deviations.
    references : ndarray, shape (N, 7), or None
        Reference ``T_base_tcp`` matched to ``t``.
    strut_values : ndarray, shape (N, 6), or None
        ``|l_i - L_i(pose)|`` [m] (see the module docstring).
    notes : tuple of str
        Human-readable remarks (e.g. rows without a pose).
    """

    t: np.ndarray
    poses: np.ndarray
    has_pose: np.ndarray
    covariances: np.ndarray
    references: np.ndarray | None = None
    strut_values: np.ndarray | None = None
    notes: tuple[str, ...] = ()

    @property
    def residual_label(self) -> str:
        """What :attr:`strut_values` measure, for the legend."""
        against = "reference" if self.references is not None else "estimate"
        return f"|l - IK({against})|"

    def __len__(self) -> int:
        return int(self.t.shape[0])


def _unit_quaternions(poses: np.ndarray, where: str, rows: np.ndarray) -> np.ndarray:
    poses = poses.copy()
    norms = np.linalg.norm(poses[rows, 3:], axis=-1)
    bad = np.flatnonzero(np.abs(norms - 1.0) > QUATERNION_READ_TOLERANCE)
    if bad.size:
        row = int(np.flatnonzero(rows)[bad[0]])
        raise DataError(
            f"{where}: row {row + 1}: quaternion norm {norms[bad[0]]:.6g}; "
            f"expected 1 within {QUATERNION_READ_TOLERANCE:g}"
        )
    poses[rows, 3:] /= norms[:, None]
    return poses


def _first_nan(table: np.ndarray, rows: np.ndarray, names: tuple[str, ...]) -> tuple[int, str] | None:
    bad = np.argwhere(rows[:, None] & ~np.isfinite(table))
    if bad.size == 0:
        return None
    return int(bad[0, 0]), names[int(bad[0, 1])]


def _platform_poses(tcp: np.ndarray, geometry: HexapodGeometry) -> np.ndarray:
    out = np.empty_like(tcp)
    T_tcp_platform = geometry.T_platform_tcp.inverse()
    for k, x in enumerate(tcp):
        out[k] = pin.SE3ToXYZQUAT(pin.XYZQUATToSE3(x) * T_tcp_platform)
    return out


def read_reference(path: str | os.PathLike[str], t: np.ndarray) -> np.ndarray:
    """Reference TCP poses ``(N, 7)`` from ``path`` at times ``t`` (N,) [s], nearest sample.

    ``path`` is a recording with ``ref_x .. ref_qw`` columns or a result file
    with ``x .. qw``; it must have a ``t`` column covering ``t``.
    """
    path = Path(path)
    table = read_table(path)
    for names in (REFERENCE_COLUMNS, POSE_COLUMNS):
        if all(name in table for name in names):
            break
    else:
        raise DataError(
            f"{path.name}: reference columns missing; expected {list(REFERENCE_COLUMNS)} "
            f"(a recording) or {list(POSE_COLUMNS)} (a result file)"
        )
    if "t" not in table:
        raise DataError(f"{path.name}: column 't' missing; the reference needs its sample times")
    t_ref = table["t"]
    poses = np.column_stack([table[name] for name in names])
    every = np.ones(len(t_ref), dtype=bool)
    nan = _first_nan(np.column_stack([t_ref, poses]), every, ("t", *names))
    if nan is not None:
        raise DataError(f"{path.name}: row {nan[0] + 1}, column {nan[1]!r}: NaN; expected finite")
    if len(t_ref) == 0 or np.any(np.diff(t_ref) <= 0):
        raise DataError(f"{path.name}: column 't' is empty or not strictly increasing")
    step = float(np.median(np.diff(t_ref))) if len(t_ref) > 1 else 0.0
    if t[0] < t_ref[0] - step or t[-1] > t_ref[-1] + step:
        raise DataError(
            f"{path.name}: reference covers t = [{t_ref[0]:.6g}, {t_ref[-1]:.6g}] s; the results "
            f"need [{t[0]:.6g}, {t[-1]:.6g}] s"
        )
    poses = _unit_quaternions(poses, path.name, every)
    right = np.clip(np.searchsorted(t_ref, t), 1, max(len(t_ref) - 1, 1))
    left = right - 1
    nearest = np.where(np.abs(t_ref[left] - t) <= np.abs(t_ref[np.minimum(right, len(t_ref) - 1)]
                                                         - t), left, right)
    return poses[np.minimum(nearest, len(t_ref) - 1)]


def load_playback(
    results: str | os.PathLike[str],
    reference: str | os.PathLike[str] | None = None,
    *,
    geometry: HexapodGeometry,
) -> Playback:
    """Read a result file (and optional reference) into a :class:`Playback`.

    Raises
    ------
    DataError
        Missing columns, a NaN pose or standard deviation on a row not
        flagged ``NO_POSE``, no row with a pose, a bad quaternion, a reference
        that does not cover the results' times.
    """
    path = Path(results)
    res = read_results(path)
    if len(res) == 0:
        raise DataError(f"{path.name}: no rows; expected at least one pose")
    no_pose = (res.flags & int(PoseFlag.NO_POSE)) != 0
    has_pose = ~no_pose
    upper = res.covariances[:, [i for i, _ in COVARIANCE_INDICES], [j for _, j in COVARIANCE_INDICES]]
    values = np.column_stack([res.poses, res.stds, upper])
    nan = _first_nan(values, has_pose, (*POSE_COLUMNS, *STD_COLUMNS, *COVARIANCE_COLUMNS))
    if nan is not None:
        raise DataError(
            f"{path.name}: row {nan[0] + 1}, column {nan[1]!r}: NaN on a row not flagged NO_POSE; "
            f"expected a finite value (or flags with the NO_POSE bit {int(PoseFlag.NO_POSE)})"
        )
    if not has_pose.any():
        raise DataError(f"{path.name}: all {len(res)} rows are flagged NO_POSE; nothing to show")
    if np.any(np.diff(res.t) <= 0):
        row = int(np.flatnonzero(np.diff(res.t) <= 0)[0]) + 2
        raise DataError(f"{path.name}: row {row}, column 't': not increasing; "
                        f"expected strictly increasing times")
    poses = _unit_quaternions(res.poses, path.name, has_pose)
    # The full covariance draws the true (tilted) ellipsoid; an older file
    # without the c_* columns gives diag(stds²) (read_results).
    covariances = np.where(has_pose[:, None, None], res.covariances, 0.0)
    notes = []
    if no_pose.any():
        notes.append(f"{int(no_pose.sum())} of {len(res)} rows have no pose (NO_POSE); "
                     f"the viewer holds the last good pose over them")
    references = None if reference is None else read_reference(reference, res.t)
    against = references if references is not None else np.where(has_pose[:, None], poses, 0.0)
    platform = _platform_poses(np.where(has_pose[:, None], against, geometry.home_pose), geometry)
    ik = strut_lengths(geometry.base_anchors, geometry.platform_anchors, platform)
    residual = np.where(has_pose[:, None] & np.isfinite(res.lengths), np.abs(res.lengths - ik), 0.0)
    return Playback(res.t, poses, has_pose, covariances, references, residual, tuple(notes))


def frame_indices(t: np.ndarray, *, fps: float, speed: float = 1.0, max_frames: int = 1500) -> np.ndarray:
    """Indices of the samples shown at ``fps`` frames per second of screen time.

    ``speed`` is recording seconds per screen second; if that gives more than
    ``max_frames`` frames the samples are spread evenly over ``max_frames``.
    """
    if not (fps > 0 and speed > 0 and max_frames >= 1):
        raise DataError(f"fps={fps!r}, speed={speed!r}, max_frames={max_frames!r}: expected > 0")
    duration = float(t[-1] - t[0])
    count = min(int(duration / speed * fps) + 1, int(max_frames), len(t))
    wanted = np.linspace(t[0], t[-1], max(count, 1))
    return np.unique(np.clip(np.searchsorted(t, wanted), 0, len(t) - 1))


def _frames(playback: Playback, indices: np.ndarray) -> Iterator[dict[str, Any]]:
    for i in indices:
        if not playback.has_pose[i]:
            continue
        yield {
            "index": int(i),
            "pose": playback.poses[i],
            "covariance": playback.covariances[i],
            "reference": None if playback.references is None else playback.references[i],
            "strut_values": None if playback.strut_values is None else playback.strut_values[i],
        }


def play(viewer: Viewer, playback: Playback, *, fps: float = 30.0, speed: float = 1.0) -> int:
    """Step ``viewer`` through ``playback`` live at ``fps``; return the number of unreachable frames."""
    indices = frame_indices(playback.t, fps=fps, speed=speed, max_frames=len(playback))
    vmax = _vmax(playback)
    unreachable = 0
    start = time.monotonic()
    for k, frame in enumerate(_frames(playback, indices)):
        ok = viewer.show(frame["pose"], covariance=frame["covariance"],
                         reference=frame["reference"], strut_values=None)
        if frame["strut_values"] is not None:
            viewer.set_strut_values(frame["strut_values"], vmax=vmax,
                                    label=playback.residual_label)
        unreachable += not ok
        time.sleep(max(0.0, start + (k + 1) / fps - time.monotonic()))
    return unreachable


def _vmax(playback: Playback) -> float | None:
    if playback.strut_values is None:
        return None
    top = float(playback.strut_values[playback.has_pose].max())
    return top if top > 0 else None


def animate(
    viewer: Viewer, playback: Playback, *, fps: float = 30.0, speed: float = 1.0,
    max_frames: int = 1500, n_sigma: float = 2.0, autoplay: bool = False,
) -> tuple[int, int]:
    """Load ``playback`` into ``viewer`` as a meshcat animation (Controls → Animations: time slider).

    The scene first shows the first frame, so a page saved afterwards opens on
    it. Scales of the ellipsoid and cone are fixed over the animation (from
    the largest covariance) so the legend holds for every frame.

    Returns
    -------
    tuple of int
        ``(frames, unreachable)``: animation frames written, and frames whose
        pose was unreachable (the last good pose was held).
    """
    indices = frame_indices(playback.t, fps=fps, speed=speed, max_frames=max_frames)
    frames = list(_frames(playback, indices)) or list(
        _frames(playback, np.flatnonzero(playback.has_pose)[:1]))
    # Only the scales come from this: the largest variance of each component.
    worst = np.diag(np.max(np.diagonal(playback.covariances[playback.has_pose], axis1=1, axis2=2),
                           axis=0))
    ellipsoid = scene.position_ellipsoid(worst, n_sigma=n_sigma)
    cone = scene.tilt_cone(worst, n_sigma=n_sigma)
    first = frames[0]
    viewer.show(first["pose"], reference=first["reference"])
    viewer.set_covariance(first["covariance"], n_sigma=n_sigma, scale=ellipsoid.scale,
                          angle_scale=cone.scale)
    if playback.strut_values is not None:
        # meshcat 0.3.2 animations cannot key material colours (three.js binds
        # tracks to the node's group, not its mesh), so the struts show the
        # worst residual of the run.
        viewer.set_strut_values(playback.strut_values[playback.has_pose].max(axis=0),
                                label=f"max {playback.residual_label} over the run")
    anim = meshcat.animation.Animation(default_framerate=fps)
    viewer._frame = None
    unreachable = 0
    for k, frame in enumerate(frames):
        shapes_ = (scene.position_ellipsoid(frame["covariance"], n_sigma=n_sigma, scale=ellipsoid.scale),
                   scene.tilt_cone(frame["covariance"], n_sigma=n_sigma, scale=cone.scale))
        unreachable += not viewer._write_frame(
            anim.at_frame(viewer._vis, k), frame["pose"], frame["reference"], shapes_,
        )
    viewer._vis.set_animation(anim, play=autoplay)
    return len(frames), unreachable

