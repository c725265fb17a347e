"""Units a file states for its channels (TDMS, MDF4, HDF5, Parquet metadata), read into SI.

A DAQ file often says what unit each channel is in. Where it does, the
reader converts the channel at the edge, by the factors of the edge rules'
own tables (:data:`~hexapod.edge_rules.time_base.TIME_UNITS`,
:data:`~hexapod.edge_rules.units.LENGTH_UNITS`, standard gravity for ``g``):
this module only adds how DAQ software spells those units and which kind of
unit each recording column must have. The rules:

- ``t``: a time unit, converted to s; ``enc1..enc6`` and ``ref_x..ref_z``: a
  length unit, converted to m; ``temp1..temp6``: °C (or K, converted to °C);
  ``ref_qx..ref_qw``: dimensionless.
- ``acc1..acc6`` are converted to the unit the estimator reads them in
  (``accel_units``: ``m/s2``, ``g`` or ``V``): between m/s² and g by standard
  gravity, between V and mV by 1000; an acceleration unit where the
  estimator reads volts (or the reverse) needs the sensor's calibration, so
  it is an error naming ``--accel-units``.
- A unit of the wrong kind (``enc1`` in ``V``) or one not in the tables is a
  :class:`~hexapod.errors.DataError` naming the column, the channel, the
  unit and the units expected. A channel without a unit is left as it is
  (``--time-units``, ``--length-units`` and ``--accel-units`` say what it is).
"""

from __future__ import annotations

from estimation.errors import DataError
from estimation.sensors.units import STANDARD_GRAVITY
from hexapod.edge_rules.time_base import TIME_UNITS
from hexapod.edge_rules.units import ACCEL_UNITS, LENGTH_UNITS

#: Per unit of each kind, the factor to the kind's SI unit (the edge rules' tables).
_FACTORS: dict[str, dict[str, float]] = {
    "time": dict(TIME_UNITS),
    "length": dict(LENGTH_UNITS),
    "acceleration": {"m/s2": 1.0, "g": STANDARD_GRAVITY},
    "voltage": {"V": 1.0, "mV": 1e-3},
    "temperature": {"degC": 1.0, "K": 1.0},
    "dimensionless": {"": 1.0},
}
#: Offsets to the kind's unit (K -> °C).
_OFFSETS: dict[str, float] = {"K": -273.15}
#: How DAQ software writes the units (lower case, without spaces) -> the tables' name.
SPELLINGS: dict[str, str] = {
    **{s: "s" for s in ("s", "sec", "second", "seconds")},
    **{s: "ms" for s in ("ms", "msec", "millisecond", "milliseconds")},
    **{s: "us" for s in ("us", "µs", "μs", "microsecond", "microseconds")},
    **{s: "m" for s in ("m", "meter", "metre", "meters", "metres")},
    **{s: "mm" for s in ("mm", "millimeter", "millimetre", "millimeters", "millimetres")},
    **{s: "um" for s in ("um", "µm", "μm", "micron", "microns", "micrometer", "micrometre")},
    **{s: "inch" for s in ("in", "inch", "inches")},
    **{s: "m/s2" for s in ("m/s2", "m/s^2", "m/s²", "m/s/s", "m*s^-2", "m·s⁻²", "ms^-2", "ms-2",
                           "m/s**2", "m.s-2", "ms⁻²")},
    **{s: "g" for s in ("g", "gn", "g0", "g_n")},
    **{s: "V" for s in ("v", "volt", "volts")},
    **{s: "mV" for s in ("mv", "millivolt", "millivolts")},
    **{s: "degC" for s in ("degc", "°c", "℃", "c", "celsius", "deg_c", "degreescelsius")},
    **{s: "K" for s in ("k", "kelvin")},
    **{s: "" for s in ("", "1", "-", "none", "dimensionless")},
}


def column_kind(column: str) -> str:
    """The kind of unit a recording column is in: ``"time"``, ``"length"``, ``"acceleration"``
    (the accelerometer columns, which may also be volts), ``"temperature"`` or ``"dimensionless"``."""
    if column == "t":
        return "time"
    if column.startswith("enc") or column in ("ref_x", "ref_y", "ref_z"):
        return "length"
    if column.startswith("acc"):
        return "acceleration"
    if column.startswith("temp"):
        return "temperature"
    return "dimensionless"


def unit_name(unit: str) -> str | None:
    """The tables' name of a unit as a file spells it (``"m/s^2"`` -> ``"m/s2"``), or None."""
    return SPELLINGS.get("".join(str(unit).split()).lower())


def _kind_of(unit: str) -> str | None:
    return next((kind for kind, table in _FACTORS.items() if unit in table), None)


def stated_unit_scale(column: str, unit: str, *, accel_units: str = "m/s2",
                      channel: str | None = None, source: str = "<memory>") -> tuple[float, float]:
    """``(scale, offset)`` taking a channel stated in ``unit`` to ``column``'s unit: ``v * scale + offset``.

    The column's unit is s, m, °C or dimensionless, and ``accel_units`` for
    ``acc1..acc6``; ``(1.0, 0.0)`` when the channel is in it already.

    Raises
    ------
    DataError
        A unit not in the tables, of the wrong kind, or volts against an
        acceleration (naming ``source``, the column, the ``channel`` and the units expected).
    """
    where = f"{source}: column {column!r}" + (f" (channel {channel!r})" if channel else "")
    kind = column_kind(column)
    if kind == "acceleration" and accel_units not in ACCEL_UNITS:
        raise DataError(f"accel_units: {accel_units!r}; expected one of {ACCEL_UNITS}")
    accepted = (list(_FACTORS["acceleration"]) + list(_FACTORS["voltage"])
                if kind == "acceleration" else list(_FACTORS[kind]))
    expected = f"expected a {kind} unit, one of {accepted}" if kind != "dimensionless" else \
        "expected no unit (a quaternion component)"
    name = unit_name(unit)
    if name is None:
        raise DataError(f"{where}: unit {unit!r} is not one this reader knows; {expected}")
    stated_kind = _kind_of(name)
    if kind == "acceleration":
        target_kind = "voltage" if accel_units == "V" else "acceleration"
        if stated_kind in ("acceleration", "voltage") and stated_kind != target_kind:
            fix = "V" if stated_kind == "voltage" else "m/s2"
            raise DataError(f"{where}: unit {unit!r}, but the estimator reads the accelerometers "
                            f"in {accel_units}: use --accel-units {fix} (accel_units = {fix!r} in "
                            f"the model file's [estimator])")
        if stated_kind == target_kind:
            table = _FACTORS[target_kind]
            return table[name] / table[accel_units], 0.0
    elif stated_kind == kind:
        return _FACTORS[kind][name], _OFFSETS.get(name, 0.0)
    raise DataError(f"{where}: unit {unit!r} is a{'n' if stated_kind[0] in 'aeiou' else ''} "
                    f"{stated_kind} unit; {expected}")


__all__ = ["SPELLINGS", "column_kind", "stated_unit_scale", "unit_name"]
