"""The result format: TCP pose, its six standard deviations, fused lengths, flags.

Columns (one row per sample): ``t`` [s]; ``x, y, z`` [m] and ``qx, qy, qz, qw``
(the estimated pose base -> TCP, XYZQUAT); ``sx, sy, sz`` [m] and
``srx, sry, srz`` [rad], the square roots of the diagonal of the 6×6 pose
covariance on the local tangent space ``[linear, angular]``
(``T_true = T_est · exp6(ξ)``); ``l1..l6`` [m], the fused strut lengths;
``flags``, an integer of :class:`PoseFlag` bits stored as a float cell; then
the full covariance as its 21 upper-triangle terms :data:`COVARIANCE_COLUMNS`,
``c_<a>_<b>`` for ``a, b`` in ``x, y, z, rx, ry, rz`` with ``a`` not after
``b`` (``c_x_x, c_x_y, ..., c_x_rz, c_y_y, ..., c_rz_rz``) [m², m·rad or rad²].
Files of older versions without them are still read; their covariance is
the diagonal of the standard deviations (:attr:`PoseResults.full_covariance`
says which). The metadata sidecar (:mod:`hexapod.io.metadata`) gives every
column's unit and the flag legend.

A row whose pose could not be computed has NaN pose and standard deviations
and the :attr:`PoseFlag.NO_POSE` bit set: a NaN is always flagged, never silent.
"""

from __future__ import annotations

import enum
import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from estimation.errors import DataError
from hexapod.io.metadata import make_metadata
from hexapod.io.tables import read_table, write_table_atomic

POSE_COLUMNS: tuple[str, ...] = ("x", "y", "z", "qx", "qy", "qz", "qw")
STD_COLUMNS: tuple[str, ...] = ("sx", "sy", "sz", "srx", "sry", "srz")
LENGTH_COLUMNS: tuple[str, ...] = tuple(f"l{i}" for i in range(1, 7))
RESULT_COLUMNS: tuple[str, ...] = ("t", *POSE_COLUMNS, *STD_COLUMNS, *LENGTH_COLUMNS, "flags")
_AXES: tuple[str, ...] = ("x", "y", "z", "rx", "ry", "rz")
#: ``(i, j)`` index pairs of the upper triangle of a 6×6 covariance, row by row.
COVARIANCE_INDICES: tuple[tuple[int, int], ...] = tuple(
    (i, j) for i in range(6) for j in range(i, 6)
)
#: The 21 covariance columns, ``c_x_x, c_x_y, ..., c_rz_rz`` (order of :data:`COVARIANCE_INDICES`).
COVARIANCE_COLUMNS: tuple[str, ...] = tuple(f"c_{_AXES[i]}_{_AXES[j]}" for i, j in COVARIANCE_INDICES)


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
    covariances
        ``(N, 6, 6)`` pose covariances [m², m·rad, rad²] on the local tangent
        space ``[linear, angular]``.
    full_covariance
        True if ``covariances`` came from the file's ``c_*`` columns; False
        for an older file, whose covariance is ``diag(stds²)``.
    """

    t: np.ndarray
    poses: np.ndarray
    stds: np.ndarray
    lengths: np.ndarray
    flags: np.ndarray
    covariances: np.ndarray
    full_covariance: bool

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


def covariance_columns(covariances: np.ndarray) -> dict[str, np.ndarray]:
    """The 21 upper-triangle columns :data:`COVARIANCE_COLUMNS` of ``(N, 6, 6)`` covariances."""
    cov = np.asarray(covariances, dtype=float)
    if cov.ndim != 3 or cov.shape[1:] != (6, 6):
        raise DataError(f"results: covariances has shape {cov.shape}; expected (N, 6, 6)")
    return {name: cov[:, i, j] for name, (i, j) in zip(COVARIANCE_COLUMNS, COVARIANCE_INDICES,
                                                        strict=True)}


def covariances_from_columns(table: Mapping[str, np.ndarray]) -> np.ndarray:
    """``(N, 6, 6)`` symmetric covariances from the 21 :data:`COVARIANCE_COLUMNS`."""
    n = len(table[COVARIANCE_COLUMNS[0]])
    cov = np.empty((n, 6, 6))
    for name, (i, j) in zip(COVARIANCE_COLUMNS, COVARIANCE_INDICES, strict=True):
        cov[:, i, j] = cov[:, j, i] = table[name]
    return cov


def result_columns(
    t: np.ndarray,
    poses: np.ndarray,
    stds: np.ndarray | None,
    lengths: np.ndarray,
    flags: np.ndarray,
    covariances: np.ndarray | None = None,
) -> dict[str, np.ndarray]:
    """Return the named columns of the result format; shapes as in :class:`PoseResults`.

    ``stds`` may be ``None`` when ``covariances`` is given (they are its
    diagonal's square roots); with ``covariances`` the 21 ``c_*`` columns
    follow ``flags``.
    """
    try:
        t = np.asarray(t, dtype=float)
    except (TypeError, ValueError):
        raise DataError(f"results: t is a {type(t).__name__}; expected an (N,) array of times") from None
    if t.ndim != 1:
        raise DataError(f"results: t has shape {t.shape}; expected (N,)")
    n = t.shape[0]
    if covariances is not None:
        cov_columns = covariance_columns(covariances)
        if len(cov_columns[COVARIANCE_COLUMNS[0]]) != n:
            raise DataError(f"results: covariances has {np.shape(covariances)[0]} rows; "
                            f"expected {n} (one per t)")
        if stds is None:
            stds = stds_from_covariances(covariances)
    elif stds is None:
        raise DataError("results: stds and covariances are both None; expected one of them")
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
    if covariances is not None:
        columns.update(cov_columns)
    return columns


def result_units() -> dict[str, tuple[str, str]]:
    """Column name -> ``(unit, description)`` of the result format (for the metadata)."""
    pose = "estimated pose base -> TCP, XYZQUAT"
    units: dict[str, tuple[str, str]] = {"t": ("s", "sample time")}
    units.update({c: ("m" if i < 3 else "", pose) for i, c in enumerate(POSE_COLUMNS)})
    units.update({c: ("m" if i < 3 else "rad", f"standard deviation of the pose along {_AXES[i]} "
                      f"(local tangent space)") for i, c in enumerate(STD_COLUMNS)})
    units.update({c: ("m", f"fused strut {i + 1} length") for i, c in enumerate(LENGTH_COLUMNS)})
    units["flags"] = ("", "PoseFlag bits (see 'flags')")
    for name, (i, j) in zip(COVARIANCE_COLUMNS, COVARIANCE_INDICES, strict=True):
        unit = "m2" if j < 3 else ("m*rad" if i < 3 else "rad2")
        units[name] = (unit, f"pose covariance [{_AXES[i]}, {_AXES[j]}] (local tangent space, "
                             f"[linear, angular])")
    return units


def flag_legend() -> dict[int, str]:
    """Bit value -> name of every :class:`PoseFlag` bit (``STRUTn``: which leg the event was on)."""
    return {int(flag.value): str(flag.name) for flag in PoseFlag}


def write_results(
    path: str | os.PathLike[str],
    t: np.ndarray,
    poses: np.ndarray,
    stds: np.ndarray | None,
    lengths: np.ndarray,
    flags: np.ndarray,
    *,
    covariances: np.ndarray | None = None,
    command: str | None = None,
    extra: Mapping[str, Any] | None = None,
) -> Path:
    """Write a result file atomically (``.csv`` or ``.npz``); return the path.

    Parameters
    ----------
    path
        Target file.
    t, poses, stds, lengths, flags
        As in :class:`PoseResults`; ``stds`` may be ``None`` if
        ``covariances`` is given.
    covariances
        ``(N, 6, 6)`` pose covariances, written as the 21 ``c_*`` columns
        (``None``: the file has the standard deviations only).
    command
        The command line, for the metadata.
    extra
        Free JSON mapping stored in the metadata (e.g. the identified model).
    """
    columns = result_columns(t, poses, stds, lengths, flags, covariances)
    units = result_units()
    metadata = make_metadata("results", {name: units[name] for name in columns},
                             command=command, flags=flag_legend(), extra=extra)
    return write_table_atomic(path, columns, metadata=metadata)


def read_results(path: str | os.PathLike[str]) -> PoseResults:
    """Read a result file written by :func:`write_results`.

    Raises
    ------
    DataError
        A missing column, some but not all ``c_*`` columns, or a non-integer
        ``flags`` cell (naming its row).
    """
    table = read_table(path)
    name = Path(path).name
    missing = [column for column in RESULT_COLUMNS if column not in table]
    if missing:
        raise DataError(f"{name}: result column(s) {missing} missing")
    flags = table["flags"]
    bad = np.flatnonzero(~np.isfinite(flags) | (flags != np.round(flags)) | (flags < 0))
    if bad.size:
        raise DataError(
            f"{name}: row {bad[0] + 1}, column 'flags': {float(flags[bad[0]])!r}; "
            f"expected a non-negative integer"
        )
    stds = np.column_stack([table[column] for column in STD_COLUMNS])
    present = [column for column in COVARIANCE_COLUMNS if column in table]
    if present and len(present) < len(COVARIANCE_COLUMNS):
        absent = [column for column in COVARIANCE_COLUMNS if column not in table]
        raise DataError(f"{name}: covariance column(s) {absent[:3]}{'...' if len(absent) > 3 else ''} "
                        f"missing; the 21 c_* columns come all or none")
    full = bool(present)
    covariances = (covariances_from_columns(table) if full
                   else np.einsum("ni,ij->nij", stds**2, np.eye(6)))
    return PoseResults(
        t=table["t"],
        poses=np.column_stack([table[column] for column in POSE_COLUMNS]),
        stds=stds,
        lengths=np.column_stack([table[column] for column in LENGTH_COLUMNS]),
        flags=flags.astype(np.int64),
        covariances=covariances,
        full_covariance=full,
    )
