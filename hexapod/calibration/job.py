"""The calibration job: a reference file and a nominal machine in, a calibrated machine file out.

The output TOML has the calibrated ``[geometry]`` (``HexapodGeometry.to_dict()``)
and a ``[calibration]`` report table (:func:`calibration_to_dict`). The strut
length offsets have no place in ``[geometry]``; they are written to
``[calibration] length_offsets_m`` (anchor length = encoder + offset), and
whoever reads encoders for the machine adds them.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from hexapod.calibration.reference import ReferenceData
from hexapod.geometry import HexapodGeometry
from kinematics.calibration import CalibrationResult, ReferenceNoise, calibrate
from kinematics.calibration_model import KinematicParameters


@dataclass(frozen=True)
class InstrumentNoise:
    """What the user states about the data: instrument and encoder stds, and a name for the report.

    ``position_std_m`` per axis [m], ``orientation_std_rad`` per axis [rad] (6-DoF
    probe), ``encoder_std_m`` [m].
    """

    name: str = "laser tracker"
    position_std_m: float = 5e-6
    orientation_std_rad: float = 20e-6
    encoder_std_m: float = 0.5e-6

    def noise(self) -> ReferenceNoise:
        """As the calibration maths take it."""
        return ReferenceNoise(self.encoder_std_m, self.position_std_m, self.orientation_std_rad)


def nominal_parameters(geometry: HexapodGeometry) -> KinematicParameters:
    """The kinematic parameters of a geometry (zero length offsets)."""
    return KinematicParameters.nominal(geometry.base_anchors, geometry.platform_anchors, geometry.tcp_offset)


def calibrated_geometry(geometry: HexapodGeometry, params: KinematicParameters) -> HexapodGeometry:
    """``geometry`` with the calibrated anchors and TCP offset (stroke, cones and home kept)."""
    return HexapodGeometry.from_arrays(
        params.base_anchors, params.platform_anchors, stroke=(geometry.length_min, geometry.length_max),
        home_pose=geometry.home_pose, base_cone=geometry.base_cone_rad,
        platform_cone=geometry.platform_cone_rad, tcp_offset=params.T_platform_tcp,
    )


def _platform_guess(geometry: HexapodGeometry, data: ReferenceData) -> np.ndarray:
    # Positions only: start each FK from the home orientation under the measured point.
    if not data.positions_only:
        return nominal_parameters(geometry).platform_poses(data.reference)
    home = np.tile(geometry.home_pose, (len(data.reference), 1))
    home[:, :3] = data.reference
    return nominal_parameters(geometry).platform_poses(home)


def calibrate_machine(geometry: HexapodGeometry, data: ReferenceData,
                      instrument: InstrumentNoise | None = None) -> CalibrationResult:
    """Calibrate ``geometry`` from checked reference data (see :func:`kinematics.calibration.calibrate`)."""
    instrument = InstrumentNoise() if instrument is None else instrument
    return calibrate(nominal_parameters(geometry), data.encoders, data.reference, instrument.noise(),
                     guess=_platform_guess(geometry, data))


def calibration_to_dict(result: CalibrationResult, instrument: InstrumentNoise, source: str
                        ) -> dict[str, Any]:
    """The ``[calibration]`` table: plain TOML types, SI units in the key names."""
    free = result.free
    return {
        "source": source,
        "instrument": instrument.name,
        "instrument_position_std_m": instrument.position_std_m,
        "instrument_orientation_std_rad": instrument.orientation_std_rad if not result.positions_only
        else 0.0,
        "encoder_std_m": instrument.encoder_std_m,
        "positions_only": result.positions_only,
        "residual_model": result.residual,
        "n_poses": result.n_poses,
        "position_rms_m": result.position_rms_m,
        "orientation_rms_rad": 0.0 if result.positions_only else result.orientation_rms_rad,
        "chi2_per_dof": result.chi2_per_dof,
        "observability_o1": result.report.observability,
        "n_identifiable": result.report.n_parameters,
        "gauge": "base frame = instrument frame; platform frame = centroid and mean orientation of "
                 "the nominal platform anchors",
        "length_offsets_m": result.parameters.length_offsets.tolist(),
        "parameter_names": [n for n, f in zip(result.names, free, strict=True) if f],
        "parameter_std": result.std[free].tolist(),
        "weak_combinations": [c.describe() for c in result.report.weak],
    }


def write_machine_file(path: str | os.PathLike[str], geometry: HexapodGeometry,
                       calibration: Mapping[str, Any], *,
                       base: str | os.PathLike[str] | None = None) -> Path:
    """Write ``[geometry]`` and ``[calibration]`` to ``path`` (over ``base``'s other sections)."""
    from hexapod.model_file import write_model_file

    return write_model_file(path, {"geometry": geometry.to_dict(), "calibration": calibration},
                            base=base, header="Machine model file; [geometry] and [calibration] "
                                              "written by `hexapod calibrate`.")


__all__ = [
    "InstrumentNoise",
    "calibrate_machine",
    "calibrated_geometry",
    "calibration_to_dict",
    "nominal_parameters",
    "write_machine_file",
]
