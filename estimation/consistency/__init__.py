"""Filter consistency: NIS/NEES, χ² bounds, innovation whiteness, NIS gating and the
model-consistency monitor."""

from estimation.consistency.bounds import chi2_interval, chi2_upper, fraction_outside
from estimation.consistency.gate import GateResult, NisGate
from estimation.consistency.monitor import MonitorSpec, MonitorState, monitor_init, monitor_step
from estimation.consistency.nis import innovation_log_likelihood, nees, nis
from estimation.consistency.whiteness import WhitenessResult, innovation_whiteness

__all__ = [
    "GateResult",
    "MonitorSpec",
    "MonitorState",
    "NisGate",
    "WhitenessResult",
    "chi2_interval",
    "chi2_upper",
    "fraction_outside",
    "innovation_log_likelihood",
    "innovation_whiteness",
    "monitor_init",
    "monitor_step",
    "nees",
    "nis",
]
