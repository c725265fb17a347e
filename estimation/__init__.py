"""One strut's signal chain: sensor error models, correction, Kalman fusion, consistency.

This package knows nothing of six struts or of kinematics. The sub-packages
are :mod:`estimation.sensors`, :mod:`estimation.correction`,
:mod:`estimation.filters` and :mod:`estimation.consistency`; their main
names are re-exported here::

    from estimation import AccelerometerSpec, EncoderSpec, fuse_strut
    spec = AccelerometerSpec.kistler_8304b2()
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from estimation.consistency import (
        NisGate,
        chi2_interval,
        chi2_upper,
        fraction_outside,
        innovation_whiteness,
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
    from estimation.sensors import (
        AccelerometerSpec,
        EncoderSpec,
        simulate_accelerometer,
        simulate_encoder,
    )

# Importing the package stays cheap (the command line's --help must not load the
# whole numerical stack): each name is imported from its module on first use.
_EXPORTS: dict[str, str] = {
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
    "EncoderSpec",
    "EstimationError",
    "FusedStrut",
    "HexapodError",
    "NisGate",
    "StateSpaceModel",
    "StrutFilter",
    "StrutModelSpec",
    "chi2_interval",
    "chi2_upper",
    "correct_acceleration",
    "design_lowpass_fir",
    "detect_rests",
    "fraction_outside",
    "fuse_strut",
    "innovation_whiteness",
    "nees",
    "nis",
    "paper_model",
    "reconstruct_velocity",
    "rts_smooth",
    "run_filter",
    "simulate_accelerometer",
    "simulate_encoder",
    "steady_state",
    "strut_model",
    "tune",
]


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        try:
            return importlib.import_module(f"{__name__}.{name}")
        except ModuleNotFoundError as exc:
            if exc.name != f"{__name__}.{name}":
                raise
            raise AttributeError(f"module {__name__!r} has no attribute {name!r}") from None
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})
