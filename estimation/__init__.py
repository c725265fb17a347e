"""One strut's signal chain: sensor error models, correction, Kalman fusion, consistency.

This package knows nothing of six struts or of kinematics. The sub-packages
are :mod:`estimation.sensors`, :mod:`estimation.correction`,
:mod:`estimation.filters` and :mod:`estimation.consistency`; their main
names are re-exported here::

    from estimation import AccelerometerSpec, EncoderSpec, fuse_strut
    spec = AccelerometerSpec.kistler_8304b2()
"""

from estimation.consistency import (
    NisGate,
    chi2_interval,
    chi2_upper,
    fraction_outside,
    innovation_whiteness,
    nees,
    nis,
)
from estimation.correction import correct_acceleration, design_lowpass_fir, detect_rests, reconstruct_velocity
from estimation.errors import ConfigError, DataError, EstimationError, HexapodError
from estimation.filters import (
    FusedStrut,
    StateSpaceModel,
    StrutFilter,
    StrutModelSpec,
    fuse_strut,
    paper_model,
    rts_smooth,
    run_filter,
    steady_state,
    strut_model,
    tune,
)
from estimation.identification import (
    ParameterEstimate,
    StrutIdentification,
    conservative_spec,
    format_identification,
    identify_strut,
    plot_identification,
)
from estimation.sensors import AccelerometerSpec, EncoderSpec, simulate_accelerometer, simulate_encoder

__all__ = [
    "AccelerometerSpec",
    "ConfigError",
    "DataError",
    "EncoderSpec",
    "EstimationError",
    "FusedStrut",
    "HexapodError",
    "NisGate",
    "ParameterEstimate",
    "StateSpaceModel",
    "StrutFilter",
    "StrutIdentification",
    "StrutModelSpec",
    "chi2_interval",
    "chi2_upper",
    "conservative_spec",
    "correct_acceleration",
    "design_lowpass_fir",
    "detect_rests",
    "format_identification",
    "fraction_outside",
    "fuse_strut",
    "identify_strut",
    "innovation_whiteness",
    "nees",
    "nis",
    "paper_model",
    "plot_identification",
    "reconstruct_velocity",
    "rts_smooth",
    "run_filter",
    "simulate_accelerometer",
    "simulate_encoder",
    "steady_state",
    "strut_model",
    "tune",
]
