"""Identification of one strut's filter model from its own recording.

Frequency response and mode peak (:mod:`.frequency`), the steady-state
innovation likelihood (:mod:`.likelihood`), its maximisation over the
:class:`~estimation.filters.StrutModelSpec` parameters (:mod:`.fit`), the
accelerometer's bias and scale factor (:mod:`.accel_terms`), the driver
with its excitation test (:mod:`.identify`), the screw's periodic lead error seen by the
accelerometer (:mod:`.lead_error`), the result and its machine-file
table (:mod:`.result`), and the report (:mod:`.report`)::

    from estimation.identification import identify_strut
    ident = identify_strut(t, encoder_m, accel_m_s2)
    fused = fuse_strut(t, encoder_m, accel_m_s2, spec=ident.spec)
"""

from estimation.identification.fit import FITTED, FitResult, fit_spec, parameter_bounds
from estimation.identification.frequency import (
    FrequencyResponse,
    ModeGuess,
    encoder_acceleration,
    measure_frf,
    mode_guess,
    transmissibility,
)
from estimation.identification.identify import (
    conservative_spec,
    identify_strut,
    is_conservative,
    unidentified,
)
from estimation.identification.lead_error import LeadErrorFit, fit_lead_error
from estimation.identification.likelihood import (
    Innovations,
    innovation_log_likelihood,
    steady_innovations,
)
from estimation.identification.report import format_identification, plot_identification
from estimation.identification.result import ParameterEstimate, StrutIdentification

__all__ = [
    "FITTED",
    "FitResult",
    "FrequencyResponse",
    "Innovations",
    "LeadErrorFit",
    "ModeGuess",
    "ParameterEstimate",
    "StrutIdentification",
    "conservative_spec",
    "encoder_acceleration",
    "fit_lead_error",
    "fit_spec",
    "format_identification",
    "identify_strut",
    "innovation_log_likelihood",
    "is_conservative",
    "measure_frf",
    "mode_guess",
    "parameter_bounds",
    "plot_identification",
    "steady_innovations",
    "transmissibility",
    "unidentified",
]
