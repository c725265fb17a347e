"""Accuracy budgets: which error source costs how many µm / µrad where in the workspace.

Sources (:mod:`~hexapod.budget.sources`) map onto the geometry-error vector of
:mod:`kinematics.sensitivity`; the static GUM budget, workspace maps, Monte
Carlo validation, dynamic (PSD) budget, design sweeps and the report build on it.
"""

from hexapod.budget.calibrated import CalibratedGeometry, calibrated_sources
from hexapod.budget.dynamic import (
    DynamicBudget,
    NoiseInput,
    dynamic_budget,
    fusion_sources,
    noise_inputs,
    strut_noise_inputs,
    strut_spec_for_sensors,
)
from hexapod.budget.iso import AxisTest, PoseTest, axis_test, pose_test
from hexapod.budget.iso_twin import TwinIsoResult, TwinIsoSpec, twin_iso
from hexapod.budget.montecarlo import MonteCarloResult, Validation, monte_carlo, validate_linear
from hexapod.budget.report import BudgetStudy, run_study, write_report
from hexapod.budget.sources import (
    SOURCE_TYPES,
    AccelerometerGrade,
    Backlash,
    BaseAnchorErrors,
    EncoderResolution,
    ErrorSource,
    FusedLengthNoise,
    LeadError,
    PeriodicLeadError,
    PlatformAnchorErrors,
    TcpOffsetError,
    ThermalExpansion,
    default_sources,
    sources_from_dict,
)
from hexapod.budget.spec import BudgetSpec, sensor_sources
from hexapod.budget.static import StaticBudget, static_budget
from hexapod.budget.sweeps import Design, DesignResult, SweepResult, design_grid, evaluate_design, run_sweep
from hexapod.budget.workspace import GridSpec, WorkspaceBudget, workspace_budget

__all__ = [
    "SOURCE_TYPES",
    "AccelerometerGrade",
    "AxisTest",
    "Backlash",
    "BaseAnchorErrors",
    "BudgetSpec",
    "BudgetStudy",
    "CalibratedGeometry",
    "Design",
    "DesignResult",
    "DynamicBudget",
    "EncoderResolution",
    "ErrorSource",
    "FusedLengthNoise",
    "GridSpec",
    "LeadError",
    "MonteCarloResult",
    "NoiseInput",
    "PeriodicLeadError",
    "PlatformAnchorErrors",
    "PoseTest",
    "StaticBudget",
    "SweepResult",
    "TcpOffsetError",
    "ThermalExpansion",
    "TwinIsoResult",
    "TwinIsoSpec",
    "Validation",
    "WorkspaceBudget",
    "axis_test",
    "calibrated_sources",
    "default_sources",
    "design_grid",
    "dynamic_budget",
    "evaluate_design",
    "fusion_sources",
    "monte_carlo",
    "noise_inputs",
    "pose_test",
    "run_study",
    "run_sweep",
    "sensor_sources",
    "sources_from_dict",
    "static_budget",
    "strut_noise_inputs",
    "strut_spec_for_sensors",
    "twin_iso",
    "validate_linear",
    "workspace_budget",
    "write_report",
]
