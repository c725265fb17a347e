"""One strut's signal chain: sensor error models, correction, Kalman fusion, consistency.

This package knows nothing of six struts or of kinematics. The sub-packages
are :mod:`estimation.sensors`, :mod:`estimation.correction`,
:mod:`estimation.filters`, :mod:`estimation.consistency` and
:mod:`estimation.faults`, :mod:`estimation.compensation`, :mod:`estimation.identification`; their main
names are re-exported here::

    from estimation import AccelerometerSpec, EncoderSpec, fuse_strut
    spec = AccelerometerSpec.kistler_8304b2()
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from estimation._infra.lazy import lazy_attributes

if TYPE_CHECKING:
    from estimation.compensation import (
        EncoderCompensation,
        fit_backlash_from_accelerometer,
        fit_with_reference,
    )
    from estimation.consistency import (
        MonitorSpec,
        NisGate,
        chi2_interval,
        chi2_upper,
        fraction_outside,
        innovation_whiteness,
        monitor_step,
        nees,
        nis,
    )
    from estimation.correction import (
        correct_acceleration,
        design_lowpass_fir,
        detect_rests,
        reconstruct_velocity,
    )
    from estimation.errors import (
        ConfigError,
        DataError,
        EstimationError,
        HexapodError,
    )
    from estimation.faults import FaultMonitor, FaultReport, FaultSpec, SensorFault, detect_faults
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
    from estimation.sensors import (
        AccelerometerSpec,
        EncoderSpec,
        simulate_accelerometer,
        simulate_encoder,
    )
# Importing the package stays cheap (the command line's --help must not load the
# whole numerical stack): each name is imported from its module on first use.
_EXPORTS: dict[str, str] = {
    "StrutIdentification": "estimation.identification",
    "ParameterEstimate": "estimation.identification",
    "identify_strut": "estimation.identification",
    "conservative_spec": "estimation.identification",
    "format_identification": "estimation.identification",
    "plot_identification": "estimation.identification",
    "EncoderCompensation": "estimation.compensation",
    "fit_backlash_from_accelerometer": "estimation.compensation",
    "fit_with_reference": "estimation.compensation",
    "MonitorSpec": "estimation.consistency",
    "monitor_step": "estimation.consistency",
    "FaultMonitor": "estimation.faults",
    "FaultReport": "estimation.faults",
    "FaultSpec": "estimation.faults",
    "SensorFault": "estimation.faults",
    "detect_faults": "estimation.faults",
    "NisGate": "estimation.consistency",
    "chi2_interval": "estimation.consistency",
    "chi2_upper": "estimation.consistency",
    "fraction_outside": "estimation.consistency",
    "innovation_whiteness": "estimation.consistency",
    "nees": "estimation.consistency",
    "nis": "estimation.consistency",
    "correct_acceleration": "estimation.correction",
    "design_lowpass_fir": "estimation.correction",
    "detect_rests": "estimation.correction",
    "reconstruct_velocity": "estimation.correction",
    "ConfigError": "estimation.errors",
    "DataError": "estimation.errors",
    "EstimationError": "estimation.errors",
    "HexapodError": "estimation.errors",
    "FusedStrut": "estimation.filters",
    "StateSpaceModel": "estimation.filters",
    "StrutFilter": "estimation.filters",
    "StrutModelSpec": "estimation.filters",
    "fuse_strut": "estimation.filters",
    "paper_model": "estimation.filters",
    "rts_smooth": "estimation.filters",
    "run_filter": "estimation.filters",
    "steady_state": "estimation.filters",
    "strut_model": "estimation.filters",
    "tune": "estimation.filters",
    "AccelerometerSpec": "estimation.sensors",
    "EncoderSpec": "estimation.sensors",
    "simulate_accelerometer": "estimation.sensors",
    "simulate_encoder": "estimation.sensors",
}

__all__ = [
    "AccelerometerSpec",
    "ConfigError",
    "DataError",
    "EncoderCompensation",
    "EncoderSpec",
    "EstimationError",
    "FaultMonitor",
    "FaultReport",
    "FaultSpec",
    "FusedStrut",
    "HexapodError",
    "MonitorSpec",
    "NisGate",
    "ParameterEstimate",
    "SensorFault",
    "StateSpaceModel",
    "StrutFilter",
    "StrutIdentification",
    "StrutModelSpec",
    "chi2_interval",
    "chi2_upper",
    "conservative_spec",
    "correct_acceleration",
    "design_lowpass_fir",
    "detect_faults",
    "detect_rests",
    "fit_backlash_from_accelerometer",
    "fit_with_reference",
    "format_identification",
    "fraction_outside",
    "fuse_strut",
    "identify_strut",
    "innovation_whiteness",
    "monitor_step",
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


__getattr__, __dir__ = lazy_attributes(__name__, _EXPORTS, __all__)
