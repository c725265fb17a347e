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

import importlib
import sys
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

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
    "lazy_attributes",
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


def lazy_attributes(
    package: str, exports: dict[str, str], names: list[str]
) -> tuple[Callable[[str], Any], Callable[[], list[str]]]:
    """PEP 562 ``__getattr__`` and ``__dir__`` for a package that re-exports names lazily.

    ``exports`` maps each public name to the module that defines it; the
    first access imports that module and caches the name in the package.
    Other names resolve to sub-modules (``package.name``). Used by this
    package, :mod:`kinematics` and :mod:`hexapod`, so that importing any of
    them (e.g. for ``hexapod --help``) does not load the numerical stack.
    """

    def get(name: str) -> Any:
        module = exports.get(name)
        if module is None:
            try:
                return importlib.import_module(f"{package}.{name}")
            except ModuleNotFoundError as exc:
                if exc.name != f"{package}.{name}":
                    raise
                raise AttributeError(f"module {package!r} has no attribute {name!r}") from None
        value = getattr(importlib.import_module(module), name)
        setattr(sys.modules[package], name, value)
        return value

    def listing() -> list[str]:
        return sorted({*vars(sys.modules[package]), *names})

    return get, listing


__getattr__, __dir__ = lazy_attributes(__name__, _EXPORTS, __all__)
