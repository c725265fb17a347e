"""Euler angles at the edges: poses from and to the angle conventions that machines publish.

Inside the project a pose is XYZQUAT (``(..., 7)``) or ``pinocchio.SE3``; users and
controllers speak Euler angles, each in its own convention. The convention is always
named in the call, as in :class:`scipy.spatial.transform.Rotation` (which does the
work): ``seq`` of three letters, upper case for intrinsic rotations (about the rotating
axes), lower case for extrinsic ones (about the fixed axes); ``"xyz"`` (rotate about
fixed x, then y, then z: ``R = Rz Ry Rx``) equals ``"ZYX"``. docs/kinematics.md names
the convention of each reference machine (LinuxCNC ``genhexkins`` A/B/C, Rubin's hexapod
``xyzrot``).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from scipy.spatial.transform import Rotation

from kinematics.errors import KinematicsError
from kinematics.se3 import as_xyzquat

_AXES = set("xyzXYZ")


def _check_seq(seq: str) -> str:
    if not (isinstance(seq, str) and len(seq) == 3 and set(seq) <= _AXES
            and (seq.islower() or seq.isupper())):
        raise KinematicsError(
            f"seq: {seq!r}; expected three axis letters, all upper case (intrinsic, e.g. 'XYZ') "
            "or all lower case (extrinsic, e.g. 'xyz')"
        )
    return seq


def from_euler(
    seq: str,
    angles: np.ndarray,
    translation: np.ndarray | None = None,
    *,
    degrees: bool = False,
) -> np.ndarray:
    """XYZQUAT poses ``(..., 7)`` from Euler angles ``(..., 3)`` and translations ``(..., 3)``.

    Parameters
    ----------
    seq : str
        Axis sequence, scipy's convention (``"XYZ"`` intrinsic, ``"xyz"`` extrinsic).
    angles : array, shape (..., 3)
        The three angles, in rad unless ``degrees=True``.
    translation : array, shape (..., 3), optional
        Translations in any length unit (returned unchanged); default zero.
    degrees : bool
        Angles in degrees.

    Returns
    -------
    ndarray, shape (..., 7)
        ``[x, y, z, qx, qy, qz, qw]`` with ``qw >= 0``; use
        :func:`kinematics.se3.xyzquat_to_se3` for a ``pinocchio.SE3``.
    """
    a = np.asarray(angles, dtype=float)
    if a.shape[-1:] != (3,) or not np.all(np.isfinite(a)):
        raise KinematicsError(f"angles: shape {a.shape}; expected finite (..., 3)")
    t = np.zeros(a.shape) if translation is None else np.asarray(translation, dtype=float)
    if t.shape[-1:] != (3,) or not np.all(np.isfinite(t)):
        raise KinematicsError(f"translation: shape {t.shape}; expected finite (..., 3)")
    batch = np.broadcast_shapes(a.shape, t.shape)[:-1]
    q = Rotation.from_euler(_check_seq(seq), a.reshape(-1, 3), degrees=degrees).as_quat()
    q = np.where(q[:, 3:4] < 0, -q, q).reshape(*a.shape[:-1], 4)
    return np.concatenate(
        [np.broadcast_to(t, (*batch, 3)), np.broadcast_to(q, (*batch, 4))], axis=-1
    )


def to_euler(seq: str, poses: np.ndarray | pin.SE3, *, degrees: bool = False) -> np.ndarray:
    """Euler angles ``(..., 3)`` of poses (XYZQUAT ``(..., 7)``, SE3 or list of SE3).

    The inverse of :func:`from_euler` for the rotation part (the translation is
    ``pose[..., :3]``). At gimbal lock scipy picks one of the equivalent triples and warns.
    """
    x = as_xyzquat(poses)
    angles = Rotation.from_quat(x[..., 3:].reshape(-1, 4)).as_euler(_check_seq(seq), degrees=degrees)
    return angles.reshape(*x.shape[:-1], 3)
