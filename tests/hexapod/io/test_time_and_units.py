"""Irregular time bases and unit sanity at the edge."""

from __future__ import annotations

import numpy as np
import pytest

from hexapod.edge_rules import TimeRules, check_accel_levels, check_lengths, check_time_unit
from hexapod.errors import ConfigError, DataError
from hexapod.io import check_time, check_units

STROKE = (0.9, 1.3)
GRAVITY = np.full(6, 9.2)  # ~vertical struts: the rest reading along each strut [m/s²]


def _jittered(n: int = 2000, dt: float = 1e-3, jitter_s: float = 30e-6, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.arange(n) * dt + rng.uniform(-jitter_s / 2, jitter_s / 2, size=n)


def test_timestamp_jitter_of_a_real_daq_is_accepted() -> None:
    t = _jittered()  # ±30 µs on consecutive steps of 1 ms: up to 3 % per step
    base = check_time(t)
    assert base.median_step == pytest.approx(1e-3, rel=1e-3)
    assert 0.01 < base.max_jitter <= 0.05 and base.gaps == () and base.short == ()
    assert base.notes("r.csv") == ()


def test_a_jittered_clock_of_six_percent_is_regular() -> None:
    # Timestamps ±3 % of the step, so steps ±6 %: within dt_tolerance (±10 %), not irregular.
    t = _jittered(jitter_s=60e-6)
    base = check_time(t)
    assert 0.05 < base.max_jitter <= 0.06 and base.irregular_rows == ()


def test_jitter_tolerance_is_configurable() -> None:
    # The same jitter under a tolerance of 1 %: read, its steps flagged irregular.
    base = check_time(_jittered(), rules=TimeRules(dt_tolerance=0.01, max_gap_factor=10.0))
    assert len(base.irregular_rows) > 100 and base.restarts == ()
    assert any("short step(s)" in line for line in base.notes("r.csv"))


def test_a_short_step_is_accepted_and_named_by_its_row() -> None:
    t = np.arange(100) * 1e-3
    t[40] -= 0.5e-3
    base = check_time(t)
    assert base.short == ((41, pytest.approx(0.5e-3)),) and base.irregular_rows == (41, 42)
    assert base.notes("r.csv")[1] == ("r.csv: 1 short step(s) in column 't' accepted, the shortest "
                                      "0.5 ms (0.5 median steps) before row 41 (flagged "
                                      "TIME_IRREGULAR)")


def test_gaps_are_accepted_and_reported_and_restart_beyond_the_limit() -> None:
    t = np.delete(np.arange(200) * 1e-3, [50, 51, 52, 120])
    base = check_time(t)
    assert [row for row, _ in base.gaps] == [51, 118] and base.restarts == ()
    assert base.notes("r.csv") == ("r.csv: 2 gap(s) in column 't' accepted, the longest 4 ms "
                                   "(4 median steps) before row 51",)
    # Over max_gap_factor periods: still read, the filters restart there.
    base = check_time(t, rules=TimeRules(dt_tolerance=0.1, max_gap_factor=3.0))
    assert base.restarts == (51,)
    assert base.notes("r.csv")[1] == ("r.csv: the filters restart after 1 gap(s) of over "
                                      "max_gap_factor periods in column 't', the first before "
                                      "row 51 (flagged RESTART)")


@pytest.mark.parametrize("tolerance, gap, match", [
    (-0.1, 10.0, r"TimeRules\.dt_tolerance: -0\.1; expected a number in \[0\.0, 0\.5\)"),
    (0.05, 1.0, r"TimeRules\.max_gap_factor: 1\.0; expected >= 1 \+ dt_tolerance = 1\.05"),
    (0.1, float("inf"), r"TimeRules\.max_gap_factor: inf; expected a number in \[1\.0, inf\)"),
])
def test_bad_time_rules(tolerance: float, gap: float, match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        TimeRules(dt_tolerance=tolerance, max_gap_factor=gap)


@pytest.mark.parametrize("t, match", [
    (np.array([0.0, 1e-3, 1e-3, 2e-3]), r"row 3, column 't': .*duplicated row"),
    (np.array([0.0, 2e-3, 1e-3]), r"row 3, column 't': .*time goes backwards"),
    (np.array([0.0, np.nan, 2e-3]), r"row 2, column 't'"),
    (np.array([0.0]), r"1 row\(s\); expected at least 2"),
])
def test_bad_time_columns(t: np.ndarray, match: str) -> None:
    with pytest.raises(DataError, match=match):
        check_time(t)


@pytest.mark.parametrize("scale, unit", [(1e3, "ms"), (1e6, "us")])
def test_time_not_in_seconds_names_the_option(scale: float, unit: str) -> None:
    with pytest.raises(DataError, match=rf"column 't': median step .* the time looks like {unit} "
                                        rf"\(a 1000 Hz stream\): use --time-units {unit}"):
        check_time_unit(np.arange(10) * 1e-3 * scale, source="r.csv")


@pytest.mark.parametrize("step", [1e-5, 1e-3, 0.05])
def test_plausible_rates_pass(step: float) -> None:
    check_time_unit(np.arange(10) * step)


def test_implausibly_fast_time_is_an_error() -> None:
    with pytest.raises(DataError, match=r"expected a sample rate between 10 Hz and 1e\+06 Hz"):
        check_time_unit(np.arange(10) * 1e-9)


@pytest.mark.parametrize("scale, unit", [(1e3, "mm"), (1e6, "um")])
def test_lengths_not_in_metres_name_the_option(scale: float, unit: str) -> None:
    lengths = np.full((20, 6), 1.1) * scale
    with pytest.raises(DataError, match=rf"column 'enc1': median .* outside the stroke \[0\.9, 1\.3\] m; "
                                        rf"it looks like {unit} \(1\.1 m\): use --length-units {unit}"):
        check_lengths(lengths, STROKE)


def test_lengths_that_match_no_unit_are_still_an_error() -> None:
    lengths = np.full((20, 6), 1.1)
    lengths[:, 4] = 0.01  # e.g. an encoder zeroed at home
    with pytest.raises(DataError, match=r"column 'enc5': median 0\.01 m; expected a strut length in "
                                        r"metres near the stroke"):
        check_lengths(lengths, STROKE)


def test_a_few_out_of_stroke_samples_are_not_a_unit_error() -> None:
    lengths = np.full((20, 6), 1.1)
    lengths[:3] = 1e3  # faults: the estimator flags them
    check_lengths(lengths, STROKE)


@pytest.mark.parametrize("level, units, match", [
    (9.2 / 9.80665, "m/s2", r"column 'acc1': rest level 0\.938\d m/s2; gravity along the strut gives "
                            r"9\.2 m/s2: it looks like g: use --accel-units g"),
    (-9.2, "m/s2", r"column 'acc1': .*opposite sign, a flipped sensor axis"),
    (2.5 + 9.2 / 9.80665, "m/s2", r"it looks like V: use --accel-units V"),
    (9.2, "g", r"rest level 9\.2 g; .*it looks like m/s2: use --accel-units m/s2"),
    (-9.2 / 9.80665, "g", r"opposite sign, a flipped sensor axis"),
], ids=["g-as-m/s2", "flipped", "volts-as-m/s2", "m/s2-as-g", "flipped-g"])
def test_accelerometer_rest_level_in_another_unit(level: float, units: str, match: str) -> None:
    rng = np.random.default_rng(5)
    accels = np.full((500, 6), 9.2) + 0.05 * rng.normal(size=(500, 6))
    accels[:, 0] = level + 0.01 * rng.normal(size=500)
    if units == "g":
        accels[:, 1:] /= 9.80665
    with pytest.raises(DataError, match=match):
        check_accel_levels(accels, GRAVITY, accel_units=units,
                           volts_to_m_s2=lambda v: (np.asarray(v) - 2.5) * 9.80665)


def test_matching_levels_and_horizontal_struts_pass() -> None:
    accels = np.full((100, 6), 9.0)
    accels[:, 5] = -0.3  # a near-horizontal strut reads ~0 in any unit: nothing to tell
    gravity = GRAVITY.copy()
    gravity[5] = 0.2
    check_accel_levels(accels, gravity)


def test_check_units_runs_all_three() -> None:
    t = np.arange(50) * 1e-3
    enc = np.full((50, 6), 1.1)
    check_units(t, enc, np.full((50, 6), 9.2), stroke=STROKE, gravity_along_struts=GRAVITY)
    with pytest.raises(DataError, match="--time-units ms"):
        check_units(t * 1e3, enc, np.full((50, 6), 9.2), stroke=STROKE)
    with pytest.raises(DataError, match=r"stroke: \(1\.3, 0\.9\); expected"):
        check_units(t, enc, enc, stroke=(1.3, 0.9))
