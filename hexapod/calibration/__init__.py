"""Geometric calibration of a machine from reference poses: file checks, the job, validation.

The maths live in :mod:`kinematics.calibration`; see ``docs/calibration.md``.
"""

from hexapod.calibration.job import (
    InstrumentNoise,
    calibrate_machine,
    calibrated_geometry,
    calibration_to_dict,
    nominal_parameters,
    write_machine_file,
)
from hexapod.calibration.reference import ReferenceData, check_reference, read_reference

__all__ = [
    "InstrumentNoise",
    "ReferenceData",
    "calibrate_machine",
    "calibrated_geometry",
    "calibration_to_dict",
    "check_reference",
    "nominal_parameters",
    "read_reference",
    "write_machine_file",
]
