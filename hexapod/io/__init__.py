"""Files: recordings in, results out (CSV, ``.npz`` or Parquet, written atomically, metadata beside).

- :mod:`hexapod.io.tables`: named float columns on disk; tolerant reading (BOM,
  quoted names, ``,`` ``;`` tab, ``#`` lines), header-first writing.
- :mod:`hexapod.io.metadata`: the JSON sidecar ``<file>.json`` (or the
  ``__metadata__`` entry of an ``.npz``): command, version, units, flags, ``extra``.
- :mod:`hexapod.io.safe_write`: atomic writes, never onto an input; :class:`OutputError`.
- :mod:`hexapod.io.recording`, :mod:`hexapod.io.results`: the two formats.
- :mod:`hexapod.io.formats`: a recording's reader by its suffix; the DAQ formats
  (:mod:`~hexapod.io.tdms_reader`, :mod:`~hexapod.io.mdf_reader`,
  :mod:`~hexapod.io.hdf5_reader`, :mod:`~hexapod.io.parquet_reader`) through a
  channel map (:mod:`hexapod.io.channels`); their libraries are optional extras
  (:mod:`hexapod.io.extras`).
- ``check_time``, ``check_units``: the edge rules (:mod:`hexapod.edge_rules`), re-exported.

Every public function raises the project's own errors
(:class:`~hexapod.errors.DataError` for bad content,
:class:`OutputError` for a file that cannot be written).
"""

from hexapod.edge_rules import TimeBase, check_time, check_units
from hexapod.io.channels import check_channel_map, parse_channel_map
from hexapod.io.columns import RECORDING_COLUMNS
from hexapod.io.formats import RECORDING_SUFFIXES
from hexapod.io.metadata import make_metadata, read_metadata, sidecar_path
from hexapod.io.recording import (
    ACCEL_COLUMNS,
    ENCODER_COLUMNS,
    REFERENCE_COLUMNS,
    REQUIRED_COLUMNS,
    TEMPERATURE_COLUMNS,
    Recording,
    read_recording,
    recording_from_columns,
    recording_units,
    write_recording,
)
from hexapod.io.results import (
    COVARIANCE_COLUMNS,
    LENGTH_COLUMNS,
    POSE_COLUMNS,
    RESULT_COLUMNS,
    STD_COLUMNS,
    PoseFlag,
    PoseResults,
    describe_flags,
    read_results,
    result_columns,
    stds_from_covariances,
    write_results,
)
from hexapod.io.safe_write import OutputError, atomic_write, check_output, check_output_folder
from hexapod.io.tables import SUFFIXES, read_table, write_table_atomic

__all__ = [
    "ACCEL_COLUMNS",
    "COVARIANCE_COLUMNS",
    "ENCODER_COLUMNS",
    "LENGTH_COLUMNS",
    "POSE_COLUMNS",
    "RECORDING_COLUMNS",
    "RECORDING_SUFFIXES",
    "REFERENCE_COLUMNS",
    "REQUIRED_COLUMNS",
    "RESULT_COLUMNS",
    "STD_COLUMNS",
    "SUFFIXES",
    "TEMPERATURE_COLUMNS",
    "OutputError",
    "PoseFlag",
    "PoseResults",
    "Recording",
    "TimeBase",
    "atomic_write",
    "check_channel_map",
    "check_output",
    "check_output_folder",
    "check_time",
    "check_units",
    "describe_flags",
    "make_metadata",
    "parse_channel_map",
    "read_metadata",
    "read_recording",
    "read_results",
    "read_table",
    "recording_from_columns",
    "recording_units",
    "result_columns",
    "sidecar_path",
    "stds_from_covariances",
    "write_recording",
    "write_results",
    "write_table_atomic",
]
