"""Actuator conventions: absolute lengths, changes from neutral, encoder counts; TOML round trip."""

from __future__ import annotations

import numpy as np
import pytest
import tomllib

from hexapod import HexapodGeometry
from hexapod.actuators import ActuatorConvention
from hexapod.errors import ConfigError, DataError


def _toml(table: dict) -> dict:
    """Through TOML text and back, as the machine file will carry it."""
    def value(v):
        if isinstance(v, str):
            return f'"{v}"'
        if isinstance(v, list):
            return "[" + ", ".join(repr(float(x)) for x in v) + "]"
        return repr(v)
    return tomllib.loads("\n".join(f"{k} = {value(v)}" for k, v in table.items()))


CONVENTIONS = {
    "absolute_mm": ActuatorConvention.absolute(units="mm"),
    "relative_um": ActuatorConvention.relative(HexapodGeometry.default().home_lengths, units="um"),
    "counts": ActuatorConvention.counts(
        per_count=[0.5, 0.5, -0.5, 0.5, 0.5, 0.25], zero_counts=[100, -3, 0, 7, 2**20, 0],
        length_at_zero_m=np.full(6, 0.8), units="um"),
}


@pytest.mark.parametrize("name", sorted(CONVENTIONS))
def test_round_trip_and_toml(name):
    conv = CONVENTIONS[name]
    rng = np.random.default_rng(4)
    L = rng.uniform(0.8, 1.4, size=(5, 6))
    assert np.allclose(conv.to_lengths(conv.from_lengths(L)), L, rtol=0, atol=1e-12)
    again = ActuatorConvention.from_dict(_toml(conv.to_dict()))
    assert np.array_equal(again.to_lengths(conv.from_lengths(L)), conv.to_lengths(conv.from_lengths(L)))


def test_each_convention_means_what_it_says():
    neutral = HexapodGeometry.default().home_lengths
    assert np.allclose(CONVENTIONS["absolute_mm"].to_lengths(np.full(6, 1234.5)), 1.2345)
    assert np.allclose(CONVENTIONS["relative_um"].to_lengths(np.full(6, 250.0)), neutral + 250e-6)
    counts = CONVENTIONS["counts"]
    L = counts.to_lengths(np.array([102, -3, 4, 7, 2**20, 8]))
    # 2 counts x 0.5 µm up; 4 counts x -0.5 µm (counting down as it extends); 8 x 0.25 µm
    assert np.allclose(L, 0.8 + np.array([1e-6, 0, -2e-6, 0, 0, 2e-6]), rtol=0, atol=1e-15)
    assert np.allclose(counts.to_length_variance(np.full(6, 1 / 12)),
                       (counts.metres_per_reading**2) / 12)


def test_errors_name_the_field():
    with pytest.raises(ConfigError, match=r"actuators.kind: 'offset'; expected one of"):
        ActuatorConvention("offset")
    with pytest.raises(ConfigError, match=r"actuators.scale: .*expected non-zero"):
        ActuatorConvention.counts(0.0, 0, np.ones(6))
    with pytest.raises(ConfigError, match=r"units: 'yard'"):
        ActuatorConvention.absolute(units="yard")
    with pytest.raises(ConfigError, match="unknown keys \\['gain'\\]"):
        ActuatorConvention.from_dict({"kind": "absolute", "gain": 2.0})
    with pytest.raises(ConfigError, match=r"actuators\.reference: .*finite"):
        ActuatorConvention.relative([1.0, np.nan, 1, 1, 1, 1])
    with pytest.raises(DataError, match=r"readings: shape \(5,\); expected \(\.\.\., 6\) in mm"):
        CONVENTIONS["absolute_mm"].to_lengths(np.ones(5))
