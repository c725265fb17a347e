"""The edge rules are one set: one function per decision, one place per number."""

from __future__ import annotations

import numpy as np
import pytest

import estimation.sensors.units as sensor_units
import hexapod.config
import hexapod.pipeline
import hexapod.units
from hexapod import edge_rules
from hexapod.cli import _files
from hexapod.edge_rules import TimeRules, classify_steps, step_key
from hexapod.pipeline.settings import EstimatorSettings


def test_a_stream_and_an_array_get_the_same_keys_and_kinds() -> None:
    rng = np.random.default_rng(4)
    dt = 1e-3
    # Jitter, short and long steps, gaps, and steps an ulp around powers of ten.
    steps = np.concatenate([dt * (1 + rng.uniform(-0.2, 0.2, 5000)), dt * rng.uniform(0.01, 30, 500),
                            [1e-3, np.nextafter(1e-3, 0), np.nextafter(1e-2, 1), 1e-4, 0.0, -1e-3]])
    rules = TimeRules.shipped()
    keys = step_key(steps[steps > 0])
    assert np.array_equal(keys, [step_key(float(s)) for s in steps[steps > 0]])
    array = classify_steps(steps, dt, rules)
    one_by_one = np.array([classify_steps(float(s), dt, rules) for s in steps])
    for kind, got in zip(("refused", "gap", "irregular"), array, strict=True):
        assert np.array_equal(got, one_by_one[:, ("refused", "gap", "irregular").index(kind)]), kind


def test_the_boundaries_of_the_step_kinds() -> None:
    rules = TimeRules(dt_tolerance=0.1, max_gap_factor=10.0)
    kinds = [classify_steps(s * 1e-3, 1e-3, rules) for s in (1.0, 1.0999, 1.1002, 0.8, 10.0, 10.01,
                                                              0.0, -1.0)]
    assert [tuple(map(bool, k)) for k in kinds] == [
        (False, False, False), (False, False, False), (False, False, True), (False, False, True),
        (False, False, True), (False, True, True), (True, False, True), (True, False, True)]


def test_one_set_of_numbers() -> None:
    # The time rules: the model file's [estimator] keys, read by the reader and the estimator.
    assert TimeRules.shipped() == EstimatorSettings().time_rules
    assert EstimatorSettings(dt_tolerance=0.2, max_gap_factor=5.0).time_rules == TimeRules(0.2, 5.0)
    # The units: defined once, re-exported where they were.
    assert hexapod.config.ACCEL_UNITS is edge_rules.ACCEL_UNITS is hexapod.pipeline.ACCEL_UNITS
    assert edge_rules.units.STANDARD_GRAVITY is sensor_units.STANDARD_GRAVITY
    assert hexapod.units.LENGTH_UNITS is edge_rules.LENGTH_UNITS
    # The command line spells its choices out (its parser imports no numpy): held equal here.
    assert _files.LENGTH_UNITS == edge_rules.RECORDING_LENGTH_UNITS
    assert set(edge_rules.RECORDING_LENGTH_UNITS) <= set(edge_rules.LENGTH_UNITS)
    assert _files.TIME_UNITS == tuple(edge_rules.TIME_UNITS)


@pytest.mark.parametrize("field, value, match", [
    ("dt_tolerance", 0.5, r"EstimatorSettings\.dt_tolerance: 0\.5; expected a number in \[0\.0, 0\.5\)"),
    ("max_gap_factor", 1.05, r"EstimatorSettings\.max_gap_factor: 1\.05; expected >= 1 \+ "
                             r"dt_tolerance = 1\.1"),
    ("dt_tolerance", True, r"EstimatorSettings\.dt_tolerance: True; expected a number"),
])
def test_bad_rules_in_settings_name_the_field(field: str, value: object, match: str) -> None:
    from hexapod.errors import ConfigError

    with pytest.raises(ConfigError, match=match):
        EstimatorSettings(**{field: value})


@pytest.mark.parametrize("level, expected, unit", [
    (9.2, 9.2, None), (9.2 / 9.80665, 9.2, "g"), (-9.2, 9.2, "flipped"),
    (2.5 + 9.2 / 9.80665, 9.2, "V"), (2.5, 0.0, "V"), (0.05, 0.0, None), (-0.05, 0.1, None),
    (5.0, 0.0, None), (0.3, 0.2, None),
], ids=["fits", "g", "flipped", "volts", "volts-horizontal", "horizontal", "horizontal-sign",
        "fits-nothing", "near-horizontal"])
def test_one_strut_and_six_struts_judge_a_rest_level_alike(level: float, expected: float,
                                                          unit: str | None) -> None:
    # The single-strut chain's check and the six-strut recording's, on the same column.
    from estimation.sensors.accelerometer import (
        AccelerometerSpec,
        check_accelerometer_units,
        inside_swing,
    )
    from hexapod.errors import DataError

    spec = AccelerometerSpec.kistler_8304b2()
    column = level + 1e-3 * np.random.default_rng(1).normal(size=400)
    words = {"g": "g read as m/s", "flipped": "flipped sensor axis", "V": "volts read as m/s"}
    if unit is None:
        check_accelerometer_units(column, spec, expected_rest_m_s2=expected)
        edge_rules.check_accel_levels(column[:, None], [expected],
                                      volts_to_m_s2=edge_rules.volts_converter([spec]),
                                      not_volts=[not inside_swing(column, spec)])
        return
    with pytest.raises(DataError, match=words[unit]):
        check_accelerometer_units(column, spec, expected_rest_m_s2=expected)
    with pytest.raises(DataError, match="flipped sensor axis" if unit == "flipped"
                       else f"it looks like {unit}"):
        edge_rules.check_accel_levels(column[:, None], [expected],
                                      volts_to_m_s2=edge_rules.volts_converter([spec]),
                                      not_volts=[not inside_swing(column, spec)])
