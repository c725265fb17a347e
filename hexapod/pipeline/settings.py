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
from dataclasses import dataclass, field, fields, replace
from typing import Any

import numpy as np
from scipy import stats

from estimation.consistency.monitor import MonitorSpec
from estimation.faults import FaultSpec
from estimation.filters.models import StrutModelSpec
from estimation.identification import is_conservative
from estimation.sensors.accelerometer import AccelerometerSpec
from estimation.sensors.encoder import EncoderSpec
from hexapod.config import Config, load_config
from hexapod.edge_rules import TimeRules
from hexapod.estimator_table import (
    ACCEL_UNITS,
    MACHINE_KEYS,
    SPEC_KEYS,
    check_settings,
    estimator_values,
)
from hexapod.io.results import PoseFlag
from hexapod.pipeline.results import strut_flags

#: ``model_source`` of settings whose strut models nobody identified.
CONSERVATIVE = "conservative"


@functools.lru_cache(maxsize=1)
def _shipped_values() -> dict[str, Any]:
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
        # The checks are the [estimator] table's, which the model file's loader runs too.
        given = {f.name: getattr(self, f.name) for f in fields(self)}
        for name, value in check_settings(given).items():
            object.__setattr__(self, name, value)

    @property
    def time_rules(self) -> TimeRules:
        """The time base's rules (:mod:`hexapod.edge_rules`): ``dt_tolerance``, ``max_gap_factor``."""
        return TimeRules(self.dt_tolerance, self.max_gap_factor)

    @property
    def identified(self) -> bool:
        """True when the strut models come from an identification (not the conservative prior)."""
        return self.model_source != CONSERVATIVE

    @property
    def conservative_struts(self) -> tuple[bool, ...]:
        """Per strut, True where it runs the conservative model: all six when nobody identified
        them, else those identification left unidentified (too short, saturated, unexcited)."""
        if not self.identified:
            return (True,) * 6
        return tuple(is_conservative(spec) for spec in self.filters)

    @property
    def no_model_flags(self) -> int:
        """``NO_MODEL`` with the bits of :attr:`conservative_struts` (0 when every strut has a
        model): the flags of every row these settings estimate."""
        return strut_flags(np.array(self.conservative_struts), PoseFlag.NO_MODEL)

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
        table: dict[str, Any] = {name: getattr(self, name) for name in MACHINE_KEYS}
        table["mode_range_hz"] = list(self.mode_range_hz[0])
        if table["gate_probability"] is None:
            table["gate_probability"] = False
        table.update({name: getattr(first, name) for name in sorted(SPEC_KEYS)})
        table["initial_std"] = dict(self.initial_std)
        for name in ("monitor", "faults"):
            spec = getattr(self, name)
            table[name] = {"enabled": False} if spec is None else {
                f.name: getattr(spec, f.name) for f in fields(spec) if getattr(spec, f.name) is not None}
        for i, spec in enumerate(self.filters[1:], start=2):
            diff = {k: getattr(spec, k) for k in sorted(SPEC_KEYS) if getattr(spec, k) != getattr(first, k)}
            if self.mode_range_hz[i - 1] != self.mode_range_hz[0]:
                diff["mode_range_hz"] = list(self.mode_range_hz[i - 1])
            if diff:
                table[f"strut{i}"] = diff
        return table




def settings_values(config: Config) -> dict[str, Any]:
    """The :class:`EstimatorSettings` fields a model file's ``[estimator]`` table sets.

    Raises :class:`ConfigError` naming ``estimator.KEY`` for an unknown key or
    a bad value (:func:`hexapod.estimator_table.estimator_values`).
    """
    return estimator_values(config.estimator, config.accelerometers, config.encoders)


__all__ = ["ACCEL_UNITS", "CONSERVATIVE", "EstimatorSettings", "settings_values"]
