"""The edge rules: what a recording's time base and units must be, decided once.

Every reader of a recording judges it by these functions and numbers: the
CSV/npz reader (:mod:`hexapod.io.recording`), the command line's unit checks,
the batch pass (:mod:`hexapod.pipeline.edge`) and the streaming
:meth:`hexapod.pipeline.PoseEstimator.step`.

- :mod:`~hexapod.edge_rules.time_base`: regular steps, irregular steps, gaps
  that restart the filters, refused times, the step length a model is
  discretised with, and the time unit's plausible rates.
- :mod:`~hexapod.edge_rules.units`: length units, the accelerometer's unit by
  its rest level, the strut lengths' unit by the stroke, and the conversion of
  accelerometer readings to m/s² (saturation judged on it).
- :mod:`~hexapod.edge_rules.stated_units`: the units a DAQ file states for its
  channels, converted by the same tables.

The table of all their numbers is in ``docs/pipeline.md`` ("Edge rules").
"""

from __future__ import annotations

from hexapod.edge_rules.stated_units import column_kind, stated_unit_scale, unit_name
from hexapod.edge_rules.time_base import (
    DT_RESOLUTION,
    MAX_RATE_HZ,
    MIN_RATE_HZ,
    TIME_UNITS,
    TIMESTAMP_ROUNDING,
    TimeBase,
    TimeRules,
    check_time,
    check_time_unit,
    classify_steps,
    step_key,
)
from hexapod.edge_rules.units import (
    ACCEL_FLOOR,
    ACCEL_TOLERANCE,
    ACCEL_UNITS,
    LENGTH_UNITS,
    RECORDING_LENGTH_UNITS,
    SATURATION_LSB,
    accelerations_si,
    check_accel_levels,
    check_accel_units,
    check_lengths,
    check_units,
    gravity_along_struts,
    length_factor,
    rest_rows,
    saturation_limits,
    volts_converter,
)

__all__ = [
    "ACCEL_FLOOR",
    "ACCEL_TOLERANCE",
    "ACCEL_UNITS",
    "DT_RESOLUTION",
    "LENGTH_UNITS",
    "MAX_RATE_HZ",
    "MIN_RATE_HZ",
    "RECORDING_LENGTH_UNITS",
    "SATURATION_LSB",
    "TIMESTAMP_ROUNDING",
    "TIME_UNITS",
    "TimeBase",
    "TimeRules",
    "accelerations_si",
    "check_accel_levels",
    "check_accel_units",
    "check_lengths",
    "check_time",
    "check_time_unit",
    "check_units",
    "classify_steps",
    "column_kind",
    "gravity_along_struts",
    "length_factor",
    "rest_rows",
    "saturation_limits",
    "stated_unit_scale",
    "step_key",
    "unit_name",
    "volts_converter",
]
