"""The reference file of a calibration run, read and checked before any maths.

One row per measured pose (CSV with a header row, or ``.npz`` with the same names):

============================  ==========  ===========================================
column                        unit        meaning
============================  ==========  ===========================================
``enc1`` ... ``enc6``         m           encoder-derived strut length at the pose
``ref_x, ref_y, ref_z``       m           TCP position from the instrument (base frame)
``ref_qx ... ref_qw``         quaternion  TCP orientation (optional; a 6-DoF probe)
============================  ==========  ===========================================

Refused, each with a message naming the rows or columns: missing columns,
NaN or infinite cells, two poses whose six encoder lengths agree within
``DUPLICATE_TOL_M`` (a repeated pose adds no geometry and usually means a
copy-paste), and numbers whose size does not fit the machine (millimetres
written where metres are expected, judged against the stroke and the
machine's size).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hexapod.errors import DataError
from hexapod.geometry import HexapodGeometry
from hexapod.io.tables import read_table

ENCODER_COLUMNS = tuple(f"enc{i}" for i in range(1, 7))
POSITION_COLUMNS = ("ref_x", "ref_y", "ref_z")
QUATERNION_COLUMNS = ("ref_qx", "ref_qy", "ref_qz", "ref_qw")
#: Two poses whose encoder lengths all agree within this are the same pose [m].
DUPLICATE_TOL_M = 1e-6


@dataclass(frozen=True, eq=False)
class ReferenceData:
    """Checked reference measurements: ``encoders`` (N, 6) [m], ``reference`` (N, 3) or (N, 7), ``source``."""

    encoders: np.ndarray
    reference: np.ndarray
    source: str

    @property
    def positions_only(self) -> bool:
        """True when the file has no orientation columns (or they were dropped)."""
        return self.reference.shape[1] == 3

    def rows(self, index: np.ndarray) -> ReferenceData:
        """The subset of poses ``index``."""
        return ReferenceData(self.encoders[index], self.reference[index], self.source)


def _check_units(encoders: np.ndarray, positions: np.ndarray, geometry: HexapodGeometry, source: str) -> None:
    size = float(np.max(np.linalg.norm(geometry.base_anchors, axis=1))) + geometry.length_max
    lo, hi = geometry.length_min, geometry.length_max
    worst = float(np.max(np.abs(encoders)))
    if worst > 10 * hi:
        raise DataError(
            f"{source}: encoder lengths up to {worst:.6g}; the machine's struts are {lo:g}..{hi:g} m "
            f"(expected metres: were millimetres written? divide by 1000)"
        )
    outside = (encoders < lo - 0.1 * (hi - lo)) | (encoders > hi + 0.1 * (hi - lo))
    if outside.any():
        row, col = (int(k) for k in np.argwhere(outside)[0])
        raise DataError(f"{source}: row {row + 1}, column enc{col + 1} = {encoders[row, col]:.6g} m outside "
                        f"the stroke [{lo:g}, {hi:g}] m")
    reach = float(np.max(np.linalg.norm(positions, axis=1)))
    if reach > 10 * size:
        raise DataError(
            f"{source}: reference positions up to {reach:.6g} from the base origin, the machine spans "
            f"about {size:.3g} m (expected metres: were millimetres written? divide by 1000)"
        )


def check_reference(encoders: np.ndarray, reference: np.ndarray, geometry: HexapodGeometry,
                    source: str = "reference") -> ReferenceData:
    """Check arrays ``(N, 6)`` and ``(N, 3 or 7)`` as a reference file is checked; return them as data."""
    enc = np.asarray(encoders, dtype=float)
    ref = np.asarray(reference, dtype=float)
    for name, arr, columns in (("encoders", enc, ENCODER_COLUMNS),
                               ("reference", ref, POSITION_COLUMNS + QUATERNION_COLUMNS)):
        bad = np.argwhere(~np.isfinite(arr))
        if bad.size:
            row, col = (int(k) for k in bad[0])
            raise DataError(f"{source}: row {row + 1}, column {columns[col]}: {arr[row, col]!r}; "
                            f"expected a finite number ({len(bad)} non-finite cell(s) in {name})")
    _check_units(enc, ref[:, :3], geometry, source)
    if ref.shape[1] == 7:
        norm = np.linalg.norm(ref[:, 3:], axis=1)
        if np.any(np.abs(norm - 1) > 1e-6):
            row = int(np.argmax(np.abs(norm - 1)))
            raise DataError(f"{source}: row {row + 1}: quaternion norm {norm[row]:.9g}; expected 1")
    gaps = np.max(np.abs(enc[:, None, :] - enc[None, :, :]), axis=-1)
    gaps[np.tril_indices(len(enc))] = np.inf
    if gaps.size and np.min(gaps) < DUPLICATE_TOL_M:
        pairs = np.argwhere(gaps < DUPLICATE_TOL_M)
        listed = ", ".join(f"{i + 1} and {j + 1}" for i, j in pairs[:5])
        raise DataError(f"{source}: duplicated poses (rows {listed}): all six encoder lengths agree within "
                        f"{DUPLICATE_TOL_M:g} m; expected distinct poses")
    return ReferenceData(enc, ref, source)


def read_reference(path: str | os.PathLike[str], geometry: HexapodGeometry, *,
                   positions_only: bool = False) -> ReferenceData:
    """Read and check a reference file (see the module docstring); ``positions_only`` drops orientations."""
    path = Path(path)
    table = read_table(path)
    missing = [c for c in ENCODER_COLUMNS + POSITION_COLUMNS if c not in table]
    if missing:
        raise DataError(f"{path}: missing column(s) {missing}; expected {list(ENCODER_COLUMNS)} and "
                        f"{list(POSITION_COLUMNS)} (+ optional {list(QUATERNION_COLUMNS)})")
    has_q = [c in table for c in QUATERNION_COLUMNS]
    if any(has_q) and not all(has_q):
        absent = [c for c in QUATERNION_COLUMNS if c not in table]
        raise DataError(f"{path}: orientation columns {absent} missing; give all of "
                        f"{list(QUATERNION_COLUMNS)} or none")
    columns = POSITION_COLUMNS + (QUATERNION_COLUMNS if all(has_q) and not positions_only else ())
    encoders = np.stack([table[c] for c in ENCODER_COLUMNS], axis=1)
    reference = np.stack([table[c] for c in columns], axis=1)
    return check_reference(encoders, reference, geometry, source=str(path))


__all__ = [
    "DUPLICATE_TOL_M",
    "ENCODER_COLUMNS",
    "POSITION_COLUMNS",
    "QUATERNION_COLUMNS",
    "ReferenceData",
    "check_reference",
    "read_reference",
]
