"""What the pose estimator returns: one estimate, a trajectory of them, and their flags."""

from __future__ import annotations

import os
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from estimation.faults import FaultReport
from hexapod.io.results import PoseFlag, describe_flags

#: Flag bits of each strut, leg 1..6.
STRUT_BITS = np.array([int(PoseFlag.strut(i)) for i in range(6)], dtype=np.int64)


def strut_flags(mask: np.ndarray, what: PoseFlag) -> int:
    """``what`` with the bits of the struts where ``mask`` ``(6,)`` is True (0 if none)."""
    if not mask.any():
        return 0
    return int(what) | int(np.bitwise_or.reduce(STRUT_BITS[mask]))


def strut_flags_rows(mask: np.ndarray, what: PoseFlag) -> np.ndarray:
    """:func:`strut_flags` of every row of ``mask`` ``(N, 6)``: ``(N,)`` int64."""
    bits = np.bitwise_or.reduce(np.where(mask, STRUT_BITS, 0), axis=1).astype(np.int64)
    return np.where(bits != 0, bits | int(what), 0)


@dataclass(frozen=True, eq=False)
class PoseEstimate:
    """The estimate at one sample.

    Attributes
    ----------
    t
        Sample time [s].
    pose
        ``T_base_tcp`` (the last good pose, held, when ``flags`` has ``NO_POSE``).
    covariance
        ``(6, 6)`` TCP pose covariance, local tangent ``[linear, angular]``
        [m², m·rad, rad²] (infinite diagonal with ``NO_POSE``).
    platform_pose
        ``T_base_platform``.
    lengths, length_covariance
        ``(6,)`` fused strut-end lengths [m], ``(6, 6)`` their covariance [m²].
    length_rates
        ``(6,)`` fused strut-end rates [m/s].
    nis
        ``(6,)`` per-strut NIS of the channels used (χ² with ``nis_dof`` dof).
    nis_dof
        ``(6,)`` number of channels in each strut's update.
    flags
        :class:`~hexapod.io.results.PoseFlag` bits.
    """

    t: float
    pose: pin.SE3
    covariance: np.ndarray
    platform_pose: pin.SE3
    lengths: np.ndarray
    length_covariance: np.ndarray
    length_rates: np.ndarray
    nis: np.ndarray
    nis_dof: np.ndarray
    flags: int

    @property
    def ok(self) -> bool:
        """True unless the pose could not be computed at this sample."""
        return not self.flags & PoseFlag.NO_POSE

    @property
    def T_base_tcp(self) -> pin.SE3:
        """The TCP pose in the base frame (``pose``)."""
        return self.pose

    @property
    def T_base_platform(self) -> pin.SE3:
        """The platform pose in the base frame (``platform_pose``)."""
        return self.platform_pose

    @property
    def P_tcp(self) -> np.ndarray:
        """``(6, 6)`` covariance of ``T_base_tcp`` on its local tangent (``covariance``)."""
        return self.covariance

    def describe(self) -> str:
        """The names of the flags set (``"OK"`` if none)."""
        return describe_flags(self.flags)


@dataclass(frozen=True, eq=False)
class EstimatedTrajectory:
    """A batch of estimates (``N`` samples).

    Attributes
    ----------
    t
        ``(N,)`` [s].
    poses, covariances
        ``(N, 7)`` TCP XYZQUAT and ``(N, 6, 6)`` covariances (NaN rows with ``NO_POSE``).
    platform_poses
        ``(N, 7)`` XYZQUAT of ``T_base_platform``.
    lengths, length_variances
        ``(N, 6)`` fused lengths [m] and their variances [m²].
    nis
        ``(N, 6)`` per-strut NIS (causal pass).
    flags
        ``(N,)`` int64 :class:`PoseFlag` bits.
    smoothed
        True when lengths and poses come from the RTS smoother.
    faults
        The sensor faults found in the recording (``FaultReport``, struts on
        its leading axis), or None when fault detection was off.
    """

    t: np.ndarray
    poses: np.ndarray
    covariances: np.ndarray
    platform_poses: np.ndarray
    lengths: np.ndarray
    length_variances: np.ndarray
    nis: np.ndarray
    flags: np.ndarray
    smoothed: bool = False
    faults: FaultReport | None = None

    def __len__(self) -> int:
        return int(self.t.shape[0])

    @property
    def T_base_tcp(self) -> np.ndarray:
        """``(N, 7)`` XYZQUAT of the TCP in the base frame (``poses``)."""
        return self.poses

    @property
    def P_tcp(self) -> np.ndarray:
        """``(N, 6, 6)`` TCP pose covariances (``covariances``)."""
        return self.covariances

    def flag_counts(self) -> dict[str, int]:
        """Rows with each flag bit set, by name (bits never set are left out)."""
        counts = {}
        for flag in PoseFlag:
            n = int(np.count_nonzero(self.flags & int(flag)))
            if n and flag.name:
                counts[flag.name] = n
        return counts


def write_trajectory(path: str | os.PathLike[str], trajectory: EstimatedTrajectory,
                     command: str | None, extra: Mapping[str, Any] | None = None) -> Path:
    """Write ``trajectory`` in the result format (full covariance), atomically; return the path.

    ``extra`` goes into the metadata: where the struts' models came from and
    what identification found (:func:`hexapod.pipeline.identify.model_metadata`).
    """
    from hexapod.io import write_results

    return write_results(path, trajectory.t, trajectory.poses, None, trajectory.lengths,
                         trajectory.flags, covariances=trajectory.covariances, command=command,
                         extra=extra)


@dataclass(frozen=True)
class WrittenTrajectory:
    """What :func:`write_trajectory_chunks` wrote: the path, the rows, the flag counts."""

    path: Path
    rows: int
    flagged: int
    flag_counts: dict[str, int]


def write_trajectory_chunks(path: str | os.PathLike[str], chunks: Iterable[EstimatedTrajectory],
                            command: str | None, extra: Mapping[str, Any] | None = None
                            ) -> WrittenTrajectory:
    """:func:`write_trajectory` of the concatenated ``chunks``, holding one chunk at a time.

    A ``.csv`` is written block by block (:class:`hexapod.io.table_writer.CsvTableWriter`,
    the same bytes as the whole-table writer, all or nothing), a ``.parquet`` one row
    group per chunk (:class:`hexapod.io.parquet_writer.ParquetTableWriter`, the metadata
    in the file); an ``.npz`` cannot be appended to, so its chunks are joined and
    written at the end.
    """
    from hexapod.io.results import (
        COVARIANCE_COLUMNS,
        RESULT_COLUMNS,
        flag_legend,
        result_columns,
        result_units,
    )
    from hexapod.io.table_writer import CsvTableWriter

    rows = flagged = 0
    counts: dict[str, int] = {}

    def counted(chunk: EstimatedTrajectory) -> EstimatedTrajectory:
        nonlocal rows, flagged
        rows += len(chunk)
        flagged += int(np.count_nonzero(chunk.flags))
        for name, n in chunk.flag_counts().items():
            counts[name] = counts.get(name, 0) + n
        return chunk

    suffix = Path(path).suffix.lower()
    if suffix not in (".csv", ".parquet"):
        pieces = [counted(chunk) for chunk in chunks]
        joined = EstimatedTrajectory(*(np.concatenate([getattr(p, name) for p in pieces])
                                       for name in ("t", "poses", "covariances",
                                                    "platform_poses", "lengths",
                                                    "length_variances", "nis", "flags")))
        written = write_trajectory(path, joined, command, extra)
        return WrittenTrajectory(written, rows, flagged, counts)
    from hexapod.io.metadata import make_metadata

    names = [*RESULT_COLUMNS, *COVARIANCE_COLUMNS]
    units = result_units()
    metadata = make_metadata("results", {name: units[name] for name in names}, command=command,
                             flags=flag_legend(), extra=extra)
    if suffix == ".parquet":
        from hexapod.io.parquet_writer import ParquetTableWriter

        # Binary columns need no formatting: each chunk is a row group, written as it comes.
        with ParquetTableWriter(path, names, metadata) as parquet:
            for chunk in chunks:
                counted(chunk)
                parquet.write(result_columns(chunk.t, chunk.poses, None, chunk.lengths,
                                             chunk.flags, chunk.covariances))
        return WrittenTrajectory(Path(path), rows, flagged, counts)
    from concurrent.futures import ThreadPoolExecutor

    # Text formatting is the long part of a long run's output: one chunk is written
    # by a worker thread while the next is estimated (the compiled scan runs
    # without the interpreter lock, so the two share the cores).
    with CsvTableWriter(path, names, metadata) as writer, \
            ThreadPoolExecutor(max_workers=1, thread_name_prefix="csv-writer") as pool:
        pending = None
        for chunk in chunks:
            counted(chunk)
            columns = result_columns(chunk.t, chunk.poses, None, chunk.lengths, chunk.flags,
                                     chunk.covariances)
            if pending is not None:
                pending.result()  # (raises the writer's error, if any)
            pending = pool.submit(writer.write, columns)
        if pending is not None:
            pending.result()
    return WrittenTrajectory(Path(path), rows, flagged, counts)


__all__ = [
    "STRUT_BITS",
    "EstimatedTrajectory",
    "PoseEstimate",
    "PoseFlag",
    "WrittenTrajectory",
    "strut_flags",
    "strut_flags_rows",
    "write_trajectory",
    "write_trajectory_chunks",
]
