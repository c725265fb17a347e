"""The project's one TOML configuration: geometry, sensors, filter tuning, twin.

Sections (every key optional; a missing key keeps the default of the shipped
``hexapod/data/default.toml``, which describes the default machine and the
paper's sensors)::

    [geometry]                 # HexapodGeometry.from_dict; empty = the default machine
    [sensors.accelerometer]    # AccelerometerSpec fields (kistler_8304b2 defaults)
    [sensors.accelerometer.strut3]   # per-strut overrides, strut1 ... strut6
    [sensors.encoder]          # EncoderSpec fields (paper_bed defaults)
    [sensors.encoder.strut3]   # per-strut overrides
    [estimator]                # the six-strut estimator: EstimatorSettings fields and the
                               # strut model of all six struts (StrutModelSpec fields)
    [estimator.strut3]         # per-strut model overrides (what identification writes)
    [estimator.initial_std]    # prior std per filter state
    [actuators]                # what the encoder columns are: absolute lengths, changes from a
                               # neutral length, or counts (hexapod.actuators.ActuatorConvention)
    [identification.strut3]    # what identification found (values, stds, source)
    [compensation.strut3]      # encoder compensation (backlash, lead-error table)
    [calibration]              # geometric calibration report
    [strut_bed]                # the single-strut bed's filter: StrutModelSpec fields +
                               # gate_probability, bias_std_m_s2, accel_units
    [twin]                     # the digital twin's own "true" StrutBedSpec scalar fields
    [twin.move]                # MoveSpec fields
    [channels]                 # which channel of a DAQ file is which recording column:
                               # enc1 = "Strut1/Position" (hexapod.io.channels)

Unknown keys and bad values raise :class:`~hexapod.errors.ConfigError`
naming the key (``strut_bed.q_jerk``). The estimator runs on exactly what the
file says; the ``[twin]`` section describes the simulated machine and is never
read by the estimator.
"""

from __future__ import annotations

import dataclasses
import os
import sys
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from pathlib import Path
from types import MappingProxyType
from typing import Any

from estimation.consistency.gate import FUSION_GATE_PROBABILITY
from estimation.filters.models import StrutModelSpec
from estimation.sensors.accelerometer import AccelerometerSpec
from estimation.sensors.encoder import EncoderSpec
from hexapod.correction_tables import check_correction_tables
from hexapod.edge_rules import ACCEL_UNITS
from hexapod.errors import ConfigError, HexapodError
from hexapod.estimator_table import estimator_values
from hexapod.field_types import check_field_types
from hexapod.geometry import HexapodGeometry
from hexapod.io.channels import check_channel_map
from hexapod.strut_bed_spec import MoveSpec, StrutBedSpec

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = ["ACCEL_UNITS", "DEFAULT_CONFIG", "Config", "FilterConfig", "load_config"]

DEFAULT_CONFIG = Path(__file__).with_name("data") / "default.toml"
N_STRUTS = 6
#: Sections of a model file.
SECTIONS: tuple[str, ...] = ("geometry", "actuators", "sensors", "estimator", "identification",
                             "compensation", "calibration", "strut_bed", "twin", "budget",
                             "channels")


@dataclass(frozen=True)
class FilterConfig:
    """The single-strut bed's filter tuning (``[strut_bed]``): the model spec plus how it is run.

    Attributes
    ----------
    model
        Noise densities, mode and nut-offset parameters.
    gate_probability
        Pass probability of the per-channel NIS gate, or None for no gate.
    bias_std_m_s2
        Prior std of the accelerometer bias after the first-rest mean [m/s²].
    accel_units
        Unit of the accelerometer column of a recording: ``"m/s2"``, ``"g"``
        or ``"V"`` (converted with the accelerometer's sensitivity and zero-g).
    """

    model: StrutModelSpec = field(default_factory=StrutModelSpec)
    gate_probability: float | None = FUSION_GATE_PROBABILITY
    bias_std_m_s2: float = 0.01
    accel_units: str = "m/s2"

    def __post_init__(self) -> None:
        p = self.gate_probability
        if p is not None and not (isinstance(p, float) and 0.0 < p < 1.0):
            raise ConfigError(f"strut_bed.gate_probability: {p!r}; expected in (0, 1) or omitted")
        if not self.bias_std_m_s2 > 0:
            raise ConfigError(f"strut_bed.bias_std_m_s2: {self.bias_std_m_s2!r}; expected > 0 m/s^2")
        if self.accel_units not in ACCEL_UNITS:
            raise ConfigError(f"strut_bed.accel_units: {self.accel_units!r}; expected one of "
                              f"{ACCEL_UNITS}")


@dataclass(frozen=True)
class Config:
    """Everything one TOML file sets, as frozen spec dataclasses.

    ``accelerometers`` and ``encoders`` hold one spec per strut (index 0..5,
    legs 1..6), the section's values with that strut's overrides applied.
    """

    geometry: HexapodGeometry
    accelerometers: tuple[AccelerometerSpec, ...]
    encoders: tuple[EncoderSpec, ...]
    strut_bed: FilterConfig
    twin: StrutBedSpec
    #: The ``[estimator]`` table, checked on loading and read by
    #: ``hexapod.pipeline.EstimatorSettings.from_config``.
    estimator: Mapping[str, Any] = field(default_factory=lambda: MappingProxyType({}))
    #: The raw ``[budget]`` table, read by ``hexapod.budget.BudgetSpec.from_dict`` (which checks it).
    budget: Mapping[str, Any] = field(default_factory=lambda: MappingProxyType({}))
    #: ``[actuators]``: what the encoder columns are (absolute lengths, changes from a
    #: neutral length, counts), read by ``hexapod.actuators.ActuatorConvention.from_dict``.
    actuators: Mapping[str, Any] = field(default_factory=lambda: MappingProxyType({}))
    #: ``[identification]``, ``[compensation]``, ``[calibration]``: what commissioning wrote.
    identification: Mapping[str, Any] = field(default_factory=lambda: MappingProxyType({}))
    compensation: Mapping[str, Any] = field(default_factory=lambda: MappingProxyType({}))
    calibration: Mapping[str, Any] = field(default_factory=lambda: MappingProxyType({}))
    #: ``[channels]``: recording column -> channel name of a DAQ file (checked keys:
    #: ``t, enc1..6, acc1..6, temp1..6, ref_x..ref_qw``), read by ``hexapod.io.read_recording``.
    channels: Mapping[str, str] = field(default_factory=lambda: MappingProxyType({}))

    @property
    def accelerometer(self) -> AccelerometerSpec:
        """The accelerometer of strut 1 (the single-strut bed)."""
        return self.accelerometers[0]

    @property
    def encoder(self) -> EncoderSpec:
        """The encoder of strut 1 (the single-strut bed)."""
        return self.encoders[0]


def _build(cls: type, table: Mapping[str, Any], where: str, base: Any = None) -> Any:
    names = {f.name for f in fields(cls) if f.init}
    unknown = sorted(set(table) - names)
    if unknown:
        raise ConfigError(f"{where}.{unknown[0]}: unknown key; expected some of {sorted(names)}")
    values = dict(table)
    check_field_types(cls, values, where)
    if "adc_range_v" in values:
        values["adc_range_v"] = tuple(values["adc_range_v"])
    try:
        return dataclasses.replace(base, **values) if base is not None else cls(**values)
    except ConfigError as exc:
        # Re-anchor the spec's own message on the TOML section.
        raise ConfigError(f"{where}: {exc}") from exc
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{where}: {exc}") from exc


def _per_strut(cls: type, table: Mapping[str, Any], where: str, base: Any) -> tuple[Any, ...]:
    shared = {k: v for k, v in table.items() if not k.startswith("strut")}
    common = _build(cls, shared, where, base)
    specs = []
    for leg in range(1, N_STRUTS + 1):
        override = table.get(f"strut{leg}", {})
        if not isinstance(override, Mapping):
            raise ConfigError(f"{where}.strut{leg}: {override!r}; expected a table of overrides")
        specs.append(_build(cls, override, f"{where}.strut{leg}", common))
    extra = sorted(k for k in table if k.startswith("strut")
                   and k not in {f"strut{i}" for i in range(1, N_STRUTS + 1)})
    if extra:
        raise ConfigError(f"{where}.{extra[0]}: unknown strut; expected strut1 ... strut6")
    return tuple(specs)


def _table(data: Mapping[str, Any], key: str, where: str) -> Mapping[str, Any]:
    value = data.get(key, {})
    if not isinstance(value, Mapping):
        raise ConfigError(f"{where}: {value!r}; expected a table")
    return value


def _config_from(data: Mapping[str, Any]) -> Config:
    unknown = sorted(set(data) - set(SECTIONS))
    if unknown:
        hint = "; the single-strut bed's [filter] is now [strut_bed]" if unknown[0] == "filter" else ""
        raise ConfigError(f"{unknown[0]}: unknown section{hint}; expected {', '.join(SECTIONS)}")
    geometry_table = _table(data, "geometry", "geometry")
    try:
        geometry = (HexapodGeometry.from_dict(geometry_table) if geometry_table
                    else HexapodGeometry.default())
    except HexapodError as exc:
        raise ConfigError(f"geometry: {exc}") from exc
    sensors = _table(data, "sensors", "sensors")
    extra = sorted(set(sensors) - {"accelerometer", "encoder"})
    if extra:
        raise ConfigError(f"sensors.{extra[0]}: unknown sensor; expected accelerometer, encoder")
    accels = _per_strut(AccelerometerSpec, _table(sensors, "accelerometer", "sensors.accelerometer"),
                        "sensors.accelerometer", AccelerometerSpec.kistler_8304b2())
    encoders = _per_strut(EncoderSpec, _table(sensors, "encoder", "sensors.encoder"),
                          "sensors.encoder", EncoderSpec.paper_bed())
    filt = dict(_table(data, "strut_bed", "strut_bed"))
    run_keys = {k: filt.pop(k) for k in ("gate_probability", "bias_std_m_s2", "accel_units")
                if k in filt}
    if run_keys.get("gate_probability") is False:
        run_keys["gate_probability"] = None
    model = _build(StrutModelSpec, filt, "strut_bed")
    try:
        filter_config = FilterConfig(model=model, **run_keys)
    except TypeError as exc:
        raise ConfigError(f"strut_bed: {exc}") from exc
    twin = dict(_table(data, "twin", "twin"))
    move = _build(MoveSpec, _table(twin, "move", "twin.move"), "twin.move")
    twin.pop("move", None)
    bed = _build(StrutBedSpec, {**twin, "encoder": encoders[0], "accelerometer": accels[0],
                                "move": move}, "twin")
    raw = {name: _frozen_table(_table(data, name, name))
           for name in ("estimator", "budget", "identification", "compensation", "calibration",
                        "actuators")}
    channels = MappingProxyType(check_channel_map(_table(data, "channels", "channels")))
    config = Config(geometry=geometry, accelerometers=accels, encoders=encoders,
                    strut_bed=filter_config, twin=bed, channels=channels, **raw)
    # Checked now, so a bad key is reported when the file is read, not mid-run.
    estimator_values(config.estimator, accels, encoders)
    check_correction_tables(config.actuators, config.compensation, config.calibration)
    return config


def _frozen_table(table: Mapping[str, Any]) -> Mapping[str, Any]:
    return MappingProxyType({k: _frozen_table(v) if isinstance(v, Mapping) else v
                             for k, v in table.items()})


def _merge(base: Mapping[str, Any], top: Mapping[str, Any]) -> dict[str, Any]:
    out = dict(base)
    for key, value in top.items():
        if isinstance(value, Mapping) and isinstance(out.get(key), Mapping):
            out[key] = _merge(out[key], value)
        else:
            out[key] = value
    return out


def _read_toml(path: Path) -> dict[str, Any]:
    if path.is_dir():
        raise ConfigError(f"{path}: is a folder; expected a TOML config file")
    try:
        with path.open("rb") as handle:
            return tomllib.load(handle)
    except FileNotFoundError as exc:
        raise ConfigError(f"{path}: no such config file") from exc
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{path}: byte {exc.start} is not UTF-8; expected a UTF-8 TOML file") from exc
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: not valid TOML ({exc})") from exc
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read ({exc.strerror or exc})") from exc


def load_config(path: str | os.PathLike[str] | None = None) -> Config:
    """Load a TOML config; keys it does not set come from the shipped default.

    Parameters
    ----------
    path
        A TOML file, or None for ``hexapod/data/default.toml`` alone.

    Raises
    ------
    ConfigError
        Not a path, a missing, unreadable or non-UTF-8 file, a folder,
        malformed TOML, unknown key, bad value (the message names the key,
        e.g. ``strut_bed.q_jerk``).
    """
    if path is not None and not isinstance(path, (str, os.PathLike)):
        raise ConfigError(f"path: {type(path).__name__} {path!r:.60}; expected a TOML file path "
                          f"(str or os.PathLike) or None")
    data = _read_toml(DEFAULT_CONFIG)
    if path is not None:
        data = _merge(data, _read_toml(Path(path)))
    return _config_from(data)
