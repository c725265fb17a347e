"""The column names of a six-strut recording (the data contract), in one place.

``t`` [s]; ``enc1..enc6`` [m]; ``acc1..acc6`` [the accelerometer unit];
optionally ``temp1..temp6`` [°C] and ``ref_x, ref_y, ref_z`` [m],
``ref_qx, ref_qy, ref_qz, ref_qw`` (the reference pose base -> TCP).
"""

from __future__ import annotations

ENCODER_COLUMNS: tuple[str, ...] = tuple(f"enc{i}" for i in range(1, 7))
ACCEL_COLUMNS: tuple[str, ...] = tuple(f"acc{i}" for i in range(1, 7))
TEMPERATURE_COLUMNS: tuple[str, ...] = tuple(f"temp{i}" for i in range(1, 7))
REFERENCE_COLUMNS: tuple[str, ...] = tuple(
    f"ref_{name}" for name in ("x", "y", "z", "qx", "qy", "qz", "qw")
)
REQUIRED_COLUMNS: tuple[str, ...] = ("t", *ENCODER_COLUMNS, *ACCEL_COLUMNS)
#: Every column a recording may have, in file order (the keys a channel map may use).
RECORDING_COLUMNS: tuple[str, ...] = (*REQUIRED_COLUMNS, *TEMPERATURE_COLUMNS, *REFERENCE_COLUMNS)

__all__ = [
    "ACCEL_COLUMNS",
    "ENCODER_COLUMNS",
    "RECORDING_COLUMNS",
    "REFERENCE_COLUMNS",
    "REQUIRED_COLUMNS",
    "TEMPERATURE_COLUMNS",
]
