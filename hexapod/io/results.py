"""The result format: TCP pose, its six standard deviations, fused lengths, flags.

Columns (one row per sample): ``t`` [s]; ``x, y, z`` [m] and ``qx, qy, qz, qw``
(the estimated pose base -> TCP, XYZQUAT); ``sx, sy, sz`` [m] and
``srx, sry, srz`` [rad], the square roots of the diagonal of the 6×6 pose
covariance on the local tangent space ``[linear, angular]``
(``T_true = T_est · exp6(ξ)``); ``l1..l6`` [m], the fused strut lengths;
``flags``, an integer of :class:`PoseFlag` bits stored as a float cell.

A row whose pose could not be computed has NaN pose and standard deviations
and the :attr:`PoseFlag.NO_POSE` bit set: a NaN is always flagged, never silent.
"""

from __future__ import annotations

import enum
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from estimation.errors import DataError
from hexapod.io.tables import read_table, write_table_atomic

POSE_COLUMNS: tuple[str, ...] = ("x", "y", "z", "qx", "qy", "qz", "qw")
STD_COLUMNS: tuple[str, ...] = ("sx", "sy", "sz", "srx", "sry", "srz")
LENGTH_COLUMNS: tuple[str, ...] = tuple(f"l{i}" for i in range(1, 7))
RESULT_COLUMNS: tuple[str, ...] = ("t", *POSE_COLUMNS, *STD_COLUMNS, *LENGTH_COLUMNS, "flags")


class PoseFlag(enum.IntFlag):
    """Per-sample flag bits of a pose estimate (``0`` = nothing to report).

    Bits 0-7 and 14-17 say what happened; bits 8-13 say to which strut (leg
    1..6), so ``ENCODER_REJECTED | STRUT3`` is a spike on leg 3's encoder.
    """

    #: An encoder reading failed the innovation (NIS) gate and was not used.
    ENCODER_REJECTED = 1 << 0
    #: An accelerometer reading was at its range limit and was not used.
    ACCEL_SATURATED = 1 << 1
    #: An accelerometer reading failed its gate and was not used.
    ACCEL_REJECTED = 1 << 2
    #: A fused strut length left the stroke ``[length_min, length_max]``.
    OUT_OF_STROKE = 1 << 3
    #: Forward kinematics failed (no convergence or singular); pose is NaN.
    NO_POSE = 1 << 4
    #: The FK Jacobian is ill-conditioned; the covariance may be unreliable.
    NEAR_SINGULAR = 1 << 5
    #: The filters are still settling from their initial covariance.
    WARMUP = 1 << 6
    #: A strut's innovations are inconsistent with its model (windowed NIS /
    #: whiteness): its accelerometer is de-weighted toward encoder-only.
    MODEL_MISMATCH = 1 << 7
    STRUT1 = 1 << 8
    STRUT2 = 1 << 9
    STRUT3 = 1 << 10
    STRUT4 = 1 << 11
    STRUT5 = 1 << 12
    STRUT6 = 1 << 13
    #: No identified strut model: the conservative model ran (about encoder-only).
    NO_MODEL = 1 << 14
    #: A strut filter (or all six, after a time gap) restarted on its encoder here.
    RESTART = 1 << 15
    #: The time step differs from the nominal period by more than its tolerance.
    TIME_IRREGULAR = 1 << 16
    #: A sensor fault was detected; the strut's accelerometer is not used.
    SENSOR_FAULT = 1 << 17

    @classmethod
    def strut(cls, index: int) -> PoseFlag:
        """Return the bit of strut array index ``index`` (0..5, leg ``index + 1``)."""
        if not 0 <= index < 6:
            raise DataError(f"strut index {index} out of range; expected 0..5")
        return cls(1 << (8 + index))


def describe_flags(flags: int) -> str:
    """Return the names of the bits set in ``flags``, ``|``-joined (``"OK"`` if none)."""
    names = [flag.name for flag in PoseFlag if flag.name and int(flags) & flag.value]
    return "|".join(names) if names else "OK"


@dataclass(frozen=True, eq=False)
class PoseResults:
    """A result file's contents.

    Attributes
    ----------
    t
        ``(N,)`` times [s].
    poses
        ``(N, 7)`` TCP poses XYZQUAT (base -> TCP).
    stds
        ``(N, 6)`` standard deviations ``[sx, sy, sz]`` [m], ``[srx, sry, srz]`` [rad].
    lengths
        ``(N, 6)`` fused strut lengths [m].
    flags
        ``(N,)`` int64 :class:`PoseFlag` bits.
    """

    t: np.ndarray
    poses: np.ndarray
    stds: np.ndarray
    lengths: np.ndarray
    flags: np.ndarray

    def __len__(self) -> int:
        return int(self.t.shape[0])


def stds_from_covariances(covariances: np.ndarray) -> np.ndarray:
    """Return ``(..., 6)`` standard deviations from ``(..., 6, 6)`` covariances.

    Negative diagonal entries (impossible for a valid covariance) raise a
    DataError rather than turning into NaN.
    """
    diagonal = np.diagonal(np.asarray(covariances, dtype=float), axis1=-2, axis2=-1)
    if np.any(diagonal < 0.0):
        raise DataError(
            f"covariance diagonal has a negative entry {diagonal.min():.3g}; expected >= 0"
        )
    return np.sqrt(diagonal)


def result_columns(
    t: np.ndarray,
    poses: np.ndarray,
    stds: np.ndarray,
    lengths: np.ndarray,
    flags: np.ndarray,
) -> dict[str, np.ndarray]:
    """Return the named columns of the result format; shapes as in :class:`PoseResults`."""
    t = np.asarray(t, dtype=float)
    n = t.shape[0]
    arrays = {"poses": (poses, 7), "stds": (stds, 6), "lengths": (lengths, 6)}
    columns: dict[str, np.ndarray] = {"t": t}
    names = {"poses": POSE_COLUMNS, "stds": STD_COLUMNS, "lengths": LENGTH_COLUMNS}
    for key, (value, width) in arrays.items():
        array = np.asarray(value, dtype=float)
        if array.shape != (n, width):
            raise DataError(f"results: {key} has shape {array.shape}; expected ({n}, {width})")
        columns.update({name: array[:, j] for j, name in enumerate(names[key])})
    flag_array = np.asarray(flags)
    if flag_array.shape != (n,):
        raise DataError(f"results: flags has shape {flag_array.shape}; expected ({n},)")
    columns["flags"] = flag_array.astype(np.int64).astype(float)
    return columns


def write_results(
    path: str | os.PathLike[str],
    t: np.ndarray,
    poses: np.ndarray,
    stds: np.ndarray,
    lengths: np.ndarray,
    flags: np.ndarray,
    *,
    header_comment: str | None = None,
) -> Path:
    """Write a result file atomically (``.csv`` or ``.npz``); return the path."""
    columns = result_columns(t, poses, stds, lengths, flags)
    return write_table_atomic(path, columns, header_comment=header_comment)


def read_results(path: str | os.PathLike[str]) -> PoseResults:
    """Read a result file written by :func:`write_results`.

    Raises
    ------
    DataError
        A missing column, or a non-integer ``flags`` cell (naming its row).
    """
    path = Path(path)
    table = read_table(path)
    missing = [name for name in RESULT_COLUMNS if name not in table]
    if missing:
        raise DataError(f"{path.name}: result column(s) {missing} missing")
    flags = table["flags"]
    bad = np.flatnonzero(~np.isfinite(flags) | (flags != np.round(flags)) | (flags < 0))
    if bad.size:
        raise DataError(
            f"{path.name}: row {bad[0] + 1}, column 'flags': {float(flags[bad[0]])!r}; "
            f"expected a non-negative integer"
        )
    return PoseResults(
        t=table["t"],
        poses=np.column_stack([table[name] for name in POSE_COLUMNS]),
        stds=np.column_stack([table[name] for name in STD_COLUMNS]),
        lengths=np.column_stack([table[name] for name in LENGTH_COLUMNS]),
        flags=flags.astype(np.int64),
    )
