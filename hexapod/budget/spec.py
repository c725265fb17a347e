"""What a budget study computes: sources, grids, Monte Carlo settings (the ``[budget]`` TOML table).

Defaults come from the project configuration (:func:`hexapod.config.load_config`,
the shipped ``default.toml``: default machine, the paper's sensors, the
project's strut filter at the twin's sample rate). The fused-length and
accelerometer sources come from that filter's steady state
(:mod:`hexapod.budget.dynamic`): its gain from the ``[estimator]`` strut model, the
noise it sees from the sensor specs. The encoder's resolution and lead errors
come from its spec, the backlash from the twin; the other sources keep their
documented defaults.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping
from dataclasses import dataclass, field, fields, replace
from typing import Any

from estimation.errors import ConfigError
from estimation.filters.models import StrutModelSpec
from estimation.sensors import AccelerometerSpec, EncoderSpec
from hexapod.budget.dynamic import dynamic_budget, fusion_sources, strut_noise_inputs, strut_spec_for_sensors
from hexapod.budget.sources import (
    SOURCE_TYPES,
    Backlash,
    BaseAnchorErrors,
    EncoderResolution,
    ErrorSource,
    LeadError,
    PeriodicLeadError,
    PlatformAnchorErrors,
    TcpOffsetError,
    ThermalExpansion,
    sources_from_dict,
)
from hexapod.budget.workspace import GridSpec
from hexapod.config import Config, load_config
from hexapod.geometry import DEFAULT_SYMMETRIC
from hexapod.workspace import DEFAULT_WORKSPACE, Workspace


@functools.lru_cache(maxsize=1)
def shipped_config() -> Config:
    """The shipped default configuration (read once)."""
    return load_config()


def estimator_strut_model(config: Config) -> StrutModelSpec:
    """The strut model the estimator runs on the machine of ``config`` (``[estimator]``).

    One source of truth: the budget's fused-length source describes the
    filter :class:`hexapod.pipeline.PoseEstimator` runs with this model file
    (strut 1's model: the budget treats the six struts alike). Without an
    identified model that is the conservative one, and the budget says what
    the encoder alone gives.
    """
    from hexapod.pipeline.settings import EstimatorSettings

    return EstimatorSettings.from_config(config).filters[0]


def sensor_sources(
    accelerometer: AccelerometerSpec | None = None,
    encoder: EncoderSpec | None = None,
    sample_rate_hz: float | None = None,
    filter_spec: StrutModelSpec | None = None,
    backlash_m: float | None = None,
) -> tuple[ErrorSource, ...]:
    """Every budget source for the given sensors and filter; ``None`` takes the shipped config's value.

    The filter's gain comes from ``filter_spec``; the noise it is fed from the
    sensors (:func:`strut_spec_for_sensors`). The encoder's cumulative
    lead-error slope is the half-width of a rectangular distribution (std
    ``slope / sqrt(3)``), its periodic amplitude an arcsine one.
    """
    shipped = shipped_config()
    accelerometer = accelerometer or shipped.accelerometer
    encoder = encoder or shipped.encoder
    rate = shipped.twin.sample_rate_hz if sample_rate_hz is None else sample_rate_hz
    tuning = estimator_strut_model(shipped) if filter_spec is None else filter_spec
    actual = strut_spec_for_sensors(accelerometer, encoder, rate, tuning)
    budget = dynamic_budget(*strut_noise_inputs(tuning, 1.0 / rate, actual), n_frequencies=256)
    fused, grade = fusion_sources(budget)
    return (
        fused,
        grade,
        EncoderResolution(resolution_m=encoder.resolution_m),
        LeadError(std_m_per_m=abs(encoder.lead_error_slope) / math.sqrt(3.0)),
        PeriodicLeadError(amplitude_m=encoder.lead_error_amplitude_m),
        ThermalExpansion(),
        Backlash(width_m=shipped.twin.backlash_m if backlash_m is None else backlash_m),
        BaseAnchorErrors(),
        PlatformAnchorErrors(),
        TcpOffsetError(),
    )


def compensated_sources(sources: tuple[ErrorSource, ...], config: Config) -> tuple[ErrorSource, ...]:
    """``sources`` with the encoder's systematic errors as the model file's compensation leaves them.

    With a ``[compensation]`` (``hexapod compensate``) the lead error is
    corrected: the cumulative row goes to zero and the once-per-turn row
    carries what the compensation's fit left (its residual RMS, as the std of
    an arcsine of amplitude ``√2·rms``); the backlash row carries the
    uncertainty of the play it subtracts. Without one, ``sources`` unchanged.
    """
    from hexapod.correction_tables import compensations_from_table

    compensations = compensations_from_table(config.compensation)
    if compensations is None:
        return sources
    residual = max(c.residual_rms_m for c in compensations)
    play = max(c.backlash_std_m if c.backlash_identified else c.backlash_m for c in compensations)
    out = []
    for source in sources:
        if isinstance(source, LeadError):
            source = replace(source, std_m_per_m=0.0)
        elif isinstance(source, PeriodicLeadError):
            source = replace(source, amplitude_m=math.sqrt(2.0) * residual)
        elif isinstance(source, Backlash):
            source = replace(source, width_m=play)
        out.append(source)
    return tuple(out)


def _merge_sources(defaults: tuple[ErrorSource, ...], table: Mapping[str, Any]) -> tuple[ErrorSource, ...]:
    exclude = table.get("exclude", [])
    unknown = set(exclude) - set(SOURCE_TYPES)
    if unknown:
        raise ConfigError(f"sources.exclude: unknown source names {sorted(unknown)}; "
                          f"expected some of {sorted(SOURCE_TYPES)}")
    given = {k: v for k, v in table.items() if k != "exclude"}
    overrides = {s.kind: s for s in sources_from_dict(given)}  # validates names and fields
    by_kind = {s.kind: s for s in defaults}
    merged = []
    for kind in dict.fromkeys([*by_kind, *overrides]):
        if kind in exclude:
            continue
        if kind in by_kind and kind in overrides:
            merged.append(replace(by_kind[kind], **dict(given[kind])))
        else:
            merged.append(overrides.get(kind, by_kind.get(kind)))
    if not merged:
        raise ConfigError("sources: every source excluded; expected at least one")
    return tuple(merged)


#: Fields set from the project configuration, not from the ``[budget]`` table.
_FROM_CONFIG = ("accelerometer", "encoder", "filter_spec", "backlash_m", "workspace")


@dataclass(frozen=True)
class BudgetSpec:
    """Settings of a budget study (``[budget]`` table; SI units).

    Attributes
    ----------
    sources : tuple of ErrorSource or None
        ``None`` (default): :func:`sensor_sources` of the fields below.
    accelerometer, encoder : AccelerometerSpec, EncoderSpec
        Sensors of each strut (default: the shipped config's, the paper's).
    filter_spec : StrutModelSpec
        The strut filter's model (default: the one the estimator runs,
        :func:`estimator_strut_model` of the model file).
    sample_rate_hz : float
        Strut filter rate [Hz] (default: the shipped twin's).
    backlash_m : float
        Default backlash width [m] (default: the shipped twin's).
    grid : GridSpec
        Slice for the workspace maps (default x-y at home height, 11 x 11).
    full_grid_points : int
        Points per axis of the full 6-D grid summary (``points**6`` poses).
    validation_points : int
        Points per axis of the 6-D grid on which Monte Carlo checks the linear budget.
    monte_carlo_samples : int
        Samples per validation pose.
    seed : int
        Seed of every random draw.
    workspace : Workspace
        Box of poses the grids must stay in.
    sweep : mapping parameter -> values
        Optional design sweep over ``HexapodGeometry.symmetric`` parameters
        (m, degrees), ranked by ``sweep_rank_by`` over the full grid; empty: none.
    sweep_rank_by : str
        ``"worst"`` or ``"rms"`` TCP position std.
    """

    sources: tuple[ErrorSource, ...] | None = None
    accelerometer: AccelerometerSpec = field(default_factory=lambda: shipped_config().accelerometer)
    encoder: EncoderSpec = field(default_factory=lambda: shipped_config().encoder)
    filter_spec: StrutModelSpec = field(
        default_factory=lambda: estimator_strut_model(shipped_config()))
    sample_rate_hz: float = field(default_factory=lambda: shipped_config().twin.sample_rate_hz)
    backlash_m: float = field(default_factory=lambda: shipped_config().twin.backlash_m)
    grid: GridSpec = field(default_factory=GridSpec)
    full_grid_points: int = 3
    validation_points: int = 2
    monte_carlo_samples: int = 20_000
    seed: int = 0
    workspace: Workspace = DEFAULT_WORKSPACE
    sweep: Mapping[str, tuple[float, ...]] = field(default_factory=dict)
    sweep_rank_by: str = "worst"

    def __post_init__(self) -> None:
        for name, low in (("full_grid_points", 2), ("validation_points", 2), ("monte_carlo_samples", 100)):
            value = getattr(self, name)
            if not (isinstance(value, int) and value >= low):
                raise ConfigError(f"budget.{name}: {value!r}; expected an integer >= {low}")
        if not (isinstance(self.sample_rate_hz, (int, float)) and self.sample_rate_hz > 0):
            raise ConfigError(f"budget.sample_rate_hz: {self.sample_rate_hz!r}; expected > 0 Hz")
        self.grid.axis_values(self.workspace)  # a grid outside the workspace fails at load time
        unknown = set(self.sweep) - set(DEFAULT_SYMMETRIC)
        if unknown:
            raise ConfigError(f"budget.sweep: unknown parameters {sorted(unknown)}; "
                              f"expected some of {sorted(DEFAULT_SYMMETRIC)}")
        object.__setattr__(self, "sweep", {k: tuple(v) for k, v in self.sweep.items()})
        if self.sweep_rank_by not in ("worst", "rms"):
            raise ConfigError(f"budget.sweep_rank_by: {self.sweep_rank_by!r}; expected 'worst' or 'rms'")
        if self.sources is None:
            object.__setattr__(self, "sources", sensor_sources(
                self.accelerometer, self.encoder, self.sample_rate_hz, self.filter_spec, self.backlash_m))

    @property
    def actual_noise(self) -> StrutModelSpec:
        """``filter_spec`` with the measurement variances the sensors really have."""
        return strut_spec_for_sensors(self.accelerometer, self.encoder, self.sample_rate_hz, self.filter_spec)

    @classmethod
    def from_dict(
        cls,
        table: Mapping[str, Any],
        *,
        config: Config | None = None,
        workspace: Workspace = DEFAULT_WORKSPACE,
    ) -> BudgetSpec:
        """From a ``[budget]`` table and the project ``config`` (default: the shipped one).

        ``[budget.sources.<kind>]`` tables override fields of the derived
        sources, ``[budget.sources] exclude = [...]`` drops sources by name;
        unknown keys, names or fields raise ``ConfigError`` naming them.
        """
        config = shipped_config() if config is None else config
        allowed = {f.name for f in fields(cls)} - set(_FROM_CONFIG)
        unknown = set(table) - allowed
        if unknown:
            raise ConfigError(f"budget: unknown keys {sorted(unknown)}; expected {sorted(allowed)}")
        scalars = {k: v for k, v in table.items() if k not in ("sources", "grid")}
        rate = scalars.pop("sample_rate_hz", config.twin.sample_rate_hz)
        if not (isinstance(rate, (int, float)) and rate > 0):
            raise ConfigError(f"budget.sample_rate_hz: {rate!r}; expected > 0 Hz")
        from_config = {"accelerometer": config.accelerometer, "encoder": config.encoder,
                       "filter_spec": estimator_strut_model(config), "backlash_m": config.twin.backlash_m}
        defaults = compensated_sources(sensor_sources(sample_rate_hz=rate, **from_config), config)
        sources = _merge_sources(defaults, dict(table.get("sources", {})))
        grid = GridSpec.from_dict(table["grid"]) if "grid" in table else GridSpec()
        return cls(sources=sources, grid=grid, workspace=workspace, sample_rate_hz=rate,
                   **from_config, **scalars)
