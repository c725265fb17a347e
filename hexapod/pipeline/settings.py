"""Settings of the six-strut pose estimator (an immutable description), read from the model file.

The ``[estimator]`` table of the machine model file maps one-to-one onto
:class:`EstimatorSettings`: its machine-wide keys are the fields of that
name, its :class:`~estimation.filters.models.StrutModelSpec` keys the strut
model of all six struts, ``[estimator.strutN]`` the overrides of strut ``N``
(what identification writes), ``[estimator.initial_std]`` the prior std per
filter state. ``EstimatorSettings()`` is the shipped file's table
(``hexapod/data/default.toml``): a *conservative* strut model that trusts the
encoder and barely the accelerometer, because nothing about a particular
machine may be assumed; the fusion beats the encoder once the struts'
dynamics are identified from the machine's own data
(:mod:`hexapod.pipeline.identify`).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping
from dataclasses import dataclass, field, fields, replace
from typing import TYPE_CHECKING, Any

import numpy as np
from scipy import stats

from estimation.consistency.monitor import MonitorSpec
from estimation.errors import ConfigError
from estimation.faults import FaultSpec
from estimation.filters.models import StrutModelSpec
from estimation.sensors.accelerometer import AccelerometerSpec
from estimation.sensors.encoder import EncoderSpec
from hexapod.edge_rules import ACCEL_UNITS, TimeRules
from hexapod.edge_rules.time_base import check_rule_values

if TYPE_CHECKING:
    from hexapod.config import Config

#: ``model_source`` of settings whose strut models nobody identified.
CONSERVATIVE = "conservative"
_N = 6
_SPEC_KEYS = frozenset(f.name for f in fields(StrutModelSpec))


def _six(value: object, kind: type, name: str) -> tuple:
    items = (value,) * _N if isinstance(value, kind) else tuple(value)  # type: ignore[arg-type]
    if len(items) != _N or not all(isinstance(item, kind) for item in items):
        raise ConfigError(f"EstimatorSettings.{name}: expected one {kind.__name__} or six")
    return items


@functools.lru_cache(maxsize=1)
def _shipped_values() -> dict[str, Any]:
    from hexapod.config import load_config

    return settings_values(load_config())


def _shipped(name: str) -> Any:
    return field(default_factory=lambda: _shipped_values()[name])


@dataclass(frozen=True)
class EstimatorSettings:
    """How the estimator treats each strut's sensors (defaults: the shipped model file).

    Attributes
    ----------
    filters
        Six :class:`StrutModelSpec` (one may be given for all six): each
        strut's model, identified or the conservative prior.
    accelerometers
        Six nominal :class:`AccelerometerSpec` (one for all six): the
        sensitivity and zero-g for unit conversion, the range for the
        saturation test, ``K_oT``/``K_ST`` for temperature compensation.
    encoders
        Six :class:`EncoderSpec` (one for all six): resolution and lead errors,
        for the sensor-fault thresholds.
    accel_units
        Unit of the recording's ``acc`` columns: ``"m/s2"``, ``"V"`` or ``"g"``.
    coupling
        Remove the pose-dependent gravity and centripetal terms (True), or
        only the gravity at the first sample (False, the ablation).
    gate_probability
        Per-channel innovation gate: a reading whose NIS ``y²/S`` exceeds the
        χ²₁ quantile of this probability is rejected and flagged; ``None``
        disables the gate.
    max_rejections
        After this many consecutive rejected encoder readings on a strut the
        filter stops trusting its own prediction: it re-starts that strut on
        the encoder (a real step, not a spike) and flags it. The encoder is
        the trusted sensor; a long run of rejections means the model, not the
        encoder, is wrong.
    initial_std
        ``(state name, std)`` pairs: prior std of the strut filter's states
        around their start values, in the states' SI units; states not named
        get ``initial_std_other``.
    initial_std_other
        Prior std of the other states [m or m/s].
    warmup_s
        Samples within this time of the start are flagged ``WARMUP`` [s].
    filter_mode
        ``"full"`` (time-varying Kalman filter, exact, needed for smoothing)
        or ``"steady"`` (constant DARE gain, for the servo-rate stream).
    dt_tolerance
        A time step within ``dt·(1 ± dt_tolerance)`` of the nominal period is
        ordinary jitter; others are flagged ``TIME_IRREGULAR``. Every step is
        discretised exactly with its own length either way.
    max_gap_factor
        A time step longer than this many nominal periods restarts the
        filters (flagged ``RESTART``) instead of predicting across it.
    mode_range_hz
        Six ``(low, high)`` pairs (one may be given for all six): where each
        strut's axial mode may physically be [Hz]. Identification accepts no
        mode outside it, and the guard bounds the strut's deflection by
        ``|a| / (2π low)²``. ``[estimator] mode_range_hz``, per strut
        ``[estimator.strutN] mode_range_hz``.
    model_source
        Where the strut models come from: ``"conservative"`` (nobody
        identified them) or the identification's source.
    monitor
        The model-consistency monitor's tuning (``[estimator.monitor]``), or
        None: no monitor.
    faults
        The sensor-fault detectors' windows and factors (``[estimator.faults]``),
        or None: no fault detection in :meth:`~hexapod.pipeline.PoseEstimator.run`.
    """

    filters: tuple[StrutModelSpec, ...] = _shipped("filters")
    accelerometers: tuple[AccelerometerSpec, ...] = _shipped("accelerometers")
    encoders: tuple[EncoderSpec, ...] = _shipped("encoders")
    accel_units: str = _shipped("accel_units")
    coupling: bool = _shipped("coupling")
    gate_probability: float | None = _shipped("gate_probability")
    max_rejections: int = _shipped("max_rejections")
    initial_std: tuple[tuple[str, float], ...] = _shipped("initial_std")
    initial_std_other: float = _shipped("initial_std_other")
    warmup_s: float = _shipped("warmup_s")
    filter_mode: str = _shipped("filter_mode")
    dt_tolerance: float = _shipped("dt_tolerance")
    max_gap_factor: float = _shipped("max_gap_factor")
    mode_range_hz: tuple[tuple[float, float], ...] = _shipped("mode_range_hz")
    model_source: str = _shipped("model_source")
    monitor: MonitorSpec | None = _shipped("monitor")  # noqa: RUF009 (a default_factory field)
    faults: FaultSpec | None = _shipped("faults")  # noqa: RUF009 (a default_factory field)

    def __post_init__(self) -> None:
        object.__setattr__(self, "filters", _six(self.filters, StrutModelSpec, "filters"))
        object.__setattr__(
            self, "accelerometers", _six(self.accelerometers, AccelerometerSpec, "accelerometers")
        )
        object.__setattr__(self, "encoders", _six(self.encoders, EncoderSpec, "encoders"))
        if self.accel_units not in ACCEL_UNITS:
            raise ConfigError(
                f"EstimatorSettings.accel_units: {self.accel_units!r}; expected one of {ACCEL_UNITS}"
            )
        if not isinstance(self.coupling, bool):
            raise ConfigError(f"EstimatorSettings.coupling: {self.coupling!r}; expected true or false")
        p = self.gate_probability
        if p is not None and not (isinstance(p, (int, float)) and 0.5 < p < 1.0):
            raise ConfigError(
                f"EstimatorSettings.gate_probability: {p!r}; expected 0.5 < p < 1 (or none)"
            )
        if not (isinstance(self.max_rejections, int) and self.max_rejections >= 1):
            raise ConfigError(
                f"EstimatorSettings.max_rejections: {self.max_rejections!r}; expected an int >= 1"
            )
        try:
            std = tuple((str(name), float(value)) for name, value in self.initial_std)
        except (TypeError, ValueError):
            raise ConfigError(
                f"EstimatorSettings.initial_std: {self.initial_std!r}; expected (name, std) pairs"
            ) from None
        for name, value in (*std, ("<other>", self.initial_std_other)):
            if not (math.isfinite(value) and value > 0):
                raise ConfigError(
                    f"EstimatorSettings.initial_std[{name!r}]: {value!r}; expected a finite std > 0"
                )
        object.__setattr__(self, "initial_std", std)
        if self.filter_mode not in ("full", "steady"):
            raise ConfigError(
                f"EstimatorSettings.filter_mode: {self.filter_mode!r}; expected 'full' or 'steady'"
            )
        if not (isinstance(self.warmup_s, (int, float)) and math.isfinite(self.warmup_s)
                and self.warmup_s >= 0.0):
            raise ConfigError(f"EstimatorSettings.warmup_s: {self.warmup_s!r}; expected a number "
                              "in [0.0, inf)")
        check_rule_values(self.dt_tolerance, self.max_gap_factor, owner="EstimatorSettings")
        object.__setattr__(self, "mode_range_hz", _mode_ranges(self.mode_range_hz))
        if self.monitor is not None and not isinstance(self.monitor, MonitorSpec):
            raise ConfigError(f"EstimatorSettings.monitor: {self.monitor!r}; expected a "
                              "MonitorSpec or None")
        if self.faults is not None and not isinstance(self.faults, FaultSpec):
            raise ConfigError(f"EstimatorSettings.faults: {self.faults!r}; expected a FaultSpec or None")
        if not isinstance(self.model_source, str) or not self.model_source:
            raise ConfigError(
                f"EstimatorSettings.model_source: {self.model_source!r}; expected a non-empty string")

    @property
    def time_rules(self) -> TimeRules:
        """The time base's rules (:mod:`hexapod.edge_rules`): ``dt_tolerance``, ``max_gap_factor``."""
        return TimeRules(self.dt_tolerance, self.max_gap_factor)

    @property
    def identified(self) -> bool:
        """True when the strut models come from an identification (not the conservative prior)."""
        return self.model_source != CONSERVATIVE

    @property
    def gate(self) -> float:
        """NIS threshold of one channel (χ²₁ quantile of ``gate_probability``; inf: no gate)."""
        if self.gate_probability is None:
            return float("inf")
        return float(stats.chi2.ppf(self.gate_probability, df=1))

    def P0(self, state_names: tuple[str, ...]) -> np.ndarray:
        """``(n, n)`` prior covariance of a strut filter with these states."""
        named = dict(self.initial_std)
        return np.diag([named.get(name, self.initial_std_other) ** 2 for name in state_names])

    @classmethod
    def from_config(cls, config: Config, **changes: object) -> EstimatorSettings:
        """Settings from a model file (:func:`hexapod.config.load_config`); ``changes`` override fields."""
        return cls(**{**settings_values(config), **changes})  # type: ignore[arg-type]

    def with_changes(self, **changes: object) -> EstimatorSettings:
        """Return a copy with ``changes`` applied (e.g. ``coupling=False``)."""
        return replace(self, **changes)

    def with_filters(self, filters: tuple[StrutModelSpec, ...], source: str) -> EstimatorSettings:
        """Return a copy running the strut models ``filters`` (six), identified from ``source``."""
        return replace(self, filters=filters, model_source=source)

    def to_table(self) -> dict[str, Any]:
        """The ``[estimator]`` table of a model file that :meth:`from_config` reads back to ``self``.

        Shared strut-model keys are those of strut 1; the other struts get
        ``strutN`` sub-tables with the keys where they differ.
        """
        first = self.filters[0]
        table: dict[str, Any] = {name: getattr(self, name) for name in _MACHINE_KEYS}
        table["mode_range_hz"] = list(self.mode_range_hz[0])
        if table["gate_probability"] is None:
            table["gate_probability"] = False
        table.update({name: getattr(first, name) for name in sorted(_SPEC_KEYS)})
        table["initial_std"] = dict(self.initial_std)
        for name in ("monitor", "faults"):
            spec = getattr(self, name)
            table[name] = {"enabled": False} if spec is None else {
                f.name: getattr(spec, f.name) for f in fields(spec) if getattr(spec, f.name) is not None}
        for i, spec in enumerate(self.filters[1:], start=2):
            diff = {k: getattr(spec, k) for k in sorted(_SPEC_KEYS) if getattr(spec, k) != getattr(first, k)}
            if self.mode_range_hz[i - 1] != self.mode_range_hz[0]:
                diff["mode_range_hz"] = list(self.mode_range_hz[i - 1])
            if diff:
                table[f"strut{i}"] = diff
        return table


#: Keys of ``[estimator]`` that are machine-wide fields of :class:`EstimatorSettings`.
_MACHINE_KEYS: tuple[str, ...] = ("accel_units", "coupling", "gate_probability", "max_rejections",
                                  "initial_std_other", "warmup_s", "filter_mode", "dt_tolerance",
                                  "max_gap_factor", "mode_range_hz", "model_source")


def _mode_ranges(value: object) -> tuple[tuple[float, float], ...]:
    """Six ``(low, high)`` pairs [Hz] from one pair or six; ConfigError names the bad one."""
    pairs = value
    if isinstance(value, (list, tuple)) and len(value) == 2 and all(
            isinstance(v, (int, float)) and not isinstance(v, bool) for v in value):
        pairs = (value,) * _N
    if not (isinstance(pairs, (list, tuple)) and len(pairs) == _N):
        raise ConfigError(f"EstimatorSettings.mode_range_hz: {value!r}; expected [low, high] in Hz "
                          f"(or {_N} such pairs) with 0 < low < high")
    out = []
    for i, pair in enumerate(pairs, start=1):
        try:
            lo, hi = (float(v) for v in pair if not isinstance(v, bool))
        except (TypeError, ValueError):
            lo = hi = math.nan
        if not (math.isfinite(lo) and math.isfinite(hi) and 0.0 < lo < hi):
            raise ConfigError(f"EstimatorSettings.mode_range_hz (strut {i}): {pair!r}; expected "
                              "[low, high] in Hz with 0 < low < high")
        out.append((lo, hi))
    return tuple(out)


def _optional_spec(kind: type, table: Mapping[str, Any], where: str) -> Any:
    """``kind(**table)``, or None for ``enabled = false``; errors name ``where.key``."""
    if not isinstance(table, Mapping):
        raise ConfigError(f"{where}: {table!r}; expected a table")
    values = dict(table)
    if values.pop("enabled", True) is False:
        return None
    unknown = sorted(set(values) - {f.name for f in fields(kind)})
    if unknown:
        raise ConfigError(f"{where}.{unknown[0]}: unknown key; expected some of "
                          f"{sorted(f.name for f in fields(kind))} or enabled")
    try:
        return kind(**values)
    except (ConfigError, TypeError, ValueError) as exc:
        raise ConfigError(f"{where}: {exc}") from exc


def settings_values(config: Config) -> dict[str, Any]:
    """The :class:`EstimatorSettings` fields a model file's ``[estimator]`` table sets.

    Raises :class:`ConfigError` naming ``estimator.KEY`` for an unknown key or
    a bad value; every field must be present (the shipped file sets them all,
    a user file inherits what it does not set).
    """
    table: Mapping[str, Any] = config.estimator
    strut_tables = {f"strut{i}" for i in range(1, _N + 1)}
    allowed = set(_MACHINE_KEYS) | _SPEC_KEYS | strut_tables | {"initial_std", "monitor", "faults"}
    unknown = sorted(set(table) - allowed)
    if unknown:
        extra = "; strut tables are strut1 ... strut6" if unknown[0].startswith("strut") else ""
        raise ConfigError(f"estimator.{unknown[0]}: unknown key{extra}; expected some of "
                          f"{sorted(set(_MACHINE_KEYS) | _SPEC_KEYS | {'initial_std', 'strutN'})}")
    missing = [k for k in (*_MACHINE_KEYS, "initial_std") if k not in table]
    if missing:
        raise ConfigError(f"estimator.{missing[0]}: missing; expected it in the model file")
    values: dict[str, Any] = {k: table[k] for k in _MACHINE_KEYS}
    if values["gate_probability"] is False:
        values["gate_probability"] = None
    stds = table["initial_std"]
    if not isinstance(stds, Mapping):
        raise ConfigError(f"estimator.initial_std: {stds!r}; expected a table of state = std")
    other = stds.get("other")
    values["initial_std"] = tuple((k, v) for k, v in stds.items() if k != "other")
    if other is not None:
        values["initial_std_other"] = other
    shared = {k: table[k] for k in _SPEC_KEYS if k in table}
    filters, ranges = [], []
    for i in range(1, _N + 1):
        # The accelerometer's own response is the sensor's data sheet, not a tuning.
        sensor = config.accelerometers[i - 1]
        response = {"accel_bandwidth_hz": sensor.bandwidth_hz,
                    "accel_bandwidth_order": min(sensor.bandwidth_order, 4)}
        override = table.get(f"strut{i}", {})
        where = f"estimator.strut{i}" if override else "estimator"
        if not isinstance(override, Mapping):
            raise ConfigError(f"estimator.strut{i}: {override!r}; expected a table of overrides")
        bad = sorted(set(override) - _SPEC_KEYS - {"mode_range_hz"})
        if bad:
            raise ConfigError(f"estimator.strut{i}.{bad[0]}: unknown key; expected some of "
                              f"{sorted(_SPEC_KEYS | {'mode_range_hz'})}")
        ranges.append(override.get("mode_range_hz", table["mode_range_hz"]))
        override = {k: v for k, v in override.items() if k != "mode_range_hz"}
        try:
            filters.append(StrutModelSpec(**{**response, **shared, **override}))
        except (ConfigError, TypeError, ValueError) as exc:
            raise ConfigError(f"{where}: {exc}") from exc
    values["filters"] = tuple(filters)
    values["mode_range_hz"] = tuple(ranges)
    for name, kind in (("monitor", MonitorSpec), ("faults", FaultSpec)):
        values[name] = _optional_spec(kind, table.get(name, {}), f"estimator.{name}")
    values["accelerometers"] = tuple(config.accelerometers)
    values["encoders"] = tuple(config.encoders)
    try:
        EstimatorSettings(**values)
    except ConfigError as exc:
        raise ConfigError(f"estimator: {exc}") from exc
    return values


__all__ = ["ACCEL_UNITS", "CONSERVATIVE", "EstimatorSettings", "settings_values"]
