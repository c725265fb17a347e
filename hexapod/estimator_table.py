"""The ``[estimator]`` table of the model file: its keys, and the checks of the estimator's settings.

:class:`hexapod.pipeline.EstimatorSettings` is the description the estimator
runs on; this module holds what its fields may be, so that reading a model
file (:func:`hexapod.config.load_config`, which reports a bad key when the
file is read, not mid-run) checks the table without importing the pipeline.
The settings' defaults are the shipped file's, so they live above the
loader; the checks live below it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import fields
from typing import Any

from estimation.consistency.monitor import MonitorSpec
from estimation.errors import ConfigError
from estimation.faults import FaultSpec
from estimation.filters.models import StrutModelSpec
from estimation.sensors.accelerometer import AccelerometerSpec
from estimation.sensors.encoder import EncoderSpec
from hexapod.edge_rules import ACCEL_UNITS
from hexapod.edge_rules.time_base import check_rule_values
from hexapod.field_types import check_field_types

__all__ = ["ACCEL_UNITS", "MACHINE_KEYS", "SPEC_KEYS", "check_settings", "estimator_values"]

#: Accelerometer units a recording may use.
_N = 6
#: Keys of ``[estimator]`` that are the strut model's (:class:`StrutModelSpec` fields).
SPEC_KEYS = frozenset(f.name for f in fields(StrutModelSpec))


def _six(value: object, kind: type, name: str) -> tuple:
    items = (value,) * _N if isinstance(value, kind) else tuple(value)  # type: ignore[arg-type]
    if len(items) != _N or not all(isinstance(item, kind) for item in items):
        raise ConfigError(f"EstimatorSettings.{name}: expected one {kind.__name__} or six")
    return items


def check_settings(values: Mapping[str, Any]) -> dict[str, Any]:
    """Check every field of :class:`~hexapod.pipeline.EstimatorSettings`; return those it normalises.

    ``values`` maps each field name to its value; the returned dict holds the
    fields given in another accepted form (one strut model for six, pairs as
    tuples). Raises :class:`ConfigError` naming ``EstimatorSettings.FIELD``.
    """
    out: dict[str, Any] = {}
    out["filters"] = _six(values["filters"], StrutModelSpec, "filters")
    out["accelerometers"] = _six(values["accelerometers"], AccelerometerSpec, "accelerometers")
    out["encoders"] = _six(values["encoders"], EncoderSpec, "encoders")
    if values["accel_units"] not in ACCEL_UNITS:
        raise ConfigError(
            f"EstimatorSettings.accel_units: {values['accel_units']!r}; expected one of {ACCEL_UNITS}"
        )
    if not isinstance(values["coupling"], bool):
        raise ConfigError(f"EstimatorSettings.coupling: {values['coupling']!r}; expected true or false")
    p = values["gate_probability"]
    if p is not None and not (isinstance(p, (int, float)) and 0.5 < p < 1.0):
        raise ConfigError(
            f"EstimatorSettings.gate_probability: {p!r}; expected 0.5 < p < 1 (or none)"
        )
    if not (isinstance(values["max_rejections"], int) and values["max_rejections"] >= 1):
        raise ConfigError(
            f"EstimatorSettings.max_rejections: {values['max_rejections']!r}; expected an int >= 1"
        )
    try:
        std = tuple((str(name), float(value)) for name, value in values["initial_std"])
    except (TypeError, ValueError):
        raise ConfigError(
            f"EstimatorSettings.initial_std: {values['initial_std']!r}; expected (name, std) pairs"
        ) from None
    for name, value in (*std, ("<other>", values["initial_std_other"])):
        if not (math.isfinite(value) and value > 0):
            raise ConfigError(
                f"EstimatorSettings.initial_std[{name!r}]: {value!r}; expected a finite std > 0"
            )
    out["initial_std"] = std
    if values["filter_mode"] not in ("full", "steady"):
        raise ConfigError(
            f"EstimatorSettings.filter_mode: {values['filter_mode']!r}; expected 'full' or 'steady'"
        )
    value = values["warmup_s"]
    if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0.0):
        raise ConfigError(f"EstimatorSettings.warmup_s: {value!r}; expected a number in [0.0, inf)")
    # The time base's rules are the edge's (one check, shared with the reader's).
    check_rule_values(values["dt_tolerance"], values["max_gap_factor"], owner="EstimatorSettings")
    out["mode_range_hz"] = _mode_ranges(values["mode_range_hz"])
    if values["monitor"] is not None and not isinstance(values["monitor"], MonitorSpec):
        raise ConfigError(f"EstimatorSettings.monitor: {values['monitor']!r}; expected a "
                          "MonitorSpec or None")
    if values["faults"] is not None and not isinstance(values["faults"], FaultSpec):
        raise ConfigError(f"EstimatorSettings.faults: {values['faults']!r}; expected a FaultSpec or None")
    if not isinstance(values["model_source"], str) or not values["model_source"]:
        raise ConfigError(
            f"EstimatorSettings.model_source: {values['model_source']!r}; expected a non-empty string")
    return out


#: Keys of ``[estimator]`` that are machine-wide fields of :class:`~hexapod.pipeline.EstimatorSettings`.
MACHINE_KEYS: tuple[str, ...] = ("accel_units", "coupling", "gate_probability", "max_rejections",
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


def estimator_values(table: Mapping[str, Any], accelerometers: Sequence[AccelerometerSpec],
                     encoders: Sequence[EncoderSpec]) -> dict[str, Any]:
    """The :class:`~hexapod.pipeline.EstimatorSettings` fields an ``[estimator]`` table sets.

    Raises :class:`ConfigError` naming ``estimator.KEY`` for an unknown key or
    a bad value; every field must be present (the shipped file sets them all,
    a user file inherits what it does not set). ``accelerometers`` and
    ``encoders`` are the six struts' sensors of the file's ``[sensors]``.
    """
    strut_tables = {f"strut{i}" for i in range(1, _N + 1)}
    allowed = set(MACHINE_KEYS) | SPEC_KEYS | strut_tables | {"initial_std", "monitor", "faults"}
    unknown = sorted(set(table) - allowed)
    if unknown:
        extra = "; strut tables are strut1 ... strut6" if unknown[0].startswith("strut") else ""
        raise ConfigError(f"estimator.{unknown[0]}: unknown key{extra}; expected some of "
                          f"{sorted(set(MACHINE_KEYS) | SPEC_KEYS | {'initial_std', 'strutN'})}")
    missing = [k for k in (*MACHINE_KEYS, "initial_std") if k not in table]
    if missing:
        raise ConfigError(f"estimator.{missing[0]}: missing; expected it in the model file")
    values: dict[str, Any] = {k: table[k] for k in MACHINE_KEYS}
    if values["gate_probability"] is False:
        values["gate_probability"] = None
    stds = table["initial_std"]
    if not isinstance(stds, Mapping):
        raise ConfigError(f"estimator.initial_std: {stds!r}; expected a table of state = std")
    other = stds.get("other")
    values["initial_std"] = tuple((k, v) for k, v in stds.items() if k != "other")
    if other is not None:
        values["initial_std_other"] = other
    shared = {k: table[k] for k in SPEC_KEYS if k in table}
    filters, ranges = [], []
    for i in range(1, _N + 1):
        # The accelerometer's own response is the sensor's data sheet, not a tuning.
        sensor = accelerometers[i - 1]
        response = {"accel_bandwidth_hz": sensor.bandwidth_hz,
                    "accel_bandwidth_order": min(sensor.bandwidth_order, 4)}
        override = table.get(f"strut{i}", {})
        where = f"estimator.strut{i}" if override else "estimator"
        if not isinstance(override, Mapping):
            raise ConfigError(f"estimator.strut{i}: {override!r}; expected a table of overrides")
        bad = sorted(set(override) - SPEC_KEYS - {"mode_range_hz"})
        if bad:
            raise ConfigError(f"estimator.strut{i}.{bad[0]}: unknown key; expected some of "
                              f"{sorted(SPEC_KEYS | {'mode_range_hz'})}")
        ranges.append(override.get("mode_range_hz", table["mode_range_hz"]))
        override = {k: v for k, v in override.items() if k != "mode_range_hz"}
        check_field_types(StrutModelSpec, {**shared, **override}, where)
        try:
            filters.append(StrutModelSpec(**{**response, **shared, **override}))
        except (ConfigError, TypeError, ValueError) as exc:
            raise ConfigError(f"{where}: {exc}") from exc
    values["filters"] = tuple(filters)
    values["mode_range_hz"] = tuple(ranges)
    for name, kind in (("monitor", MonitorSpec), ("faults", FaultSpec)):
        values[name] = _optional_spec(kind, table.get(name, {}), f"estimator.{name}")
    values["accelerometers"] = tuple(accelerometers)
    values["encoders"] = tuple(encoders)
    try:
        check_settings(values)
    except ConfigError as exc:
        raise ConfigError(f"estimator: {exc}") from exc
    return values
