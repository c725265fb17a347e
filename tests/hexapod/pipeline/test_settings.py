"""Tests of the estimator settings: defaults, checks, the TOML configuration."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import tomli_w
from scipy import stats

from hexapod.config import load_config
from hexapod.errors import ConfigError
from hexapod.pipeline import EstimatorSettings


def test_defaults_are_the_shipped_file_and_conservative() -> None:
    settings = EstimatorSettings()
    # One source of truth: the shipped model file's [estimator] table.
    assert EstimatorSettings.from_config(load_config()) == settings
    assert not settings.identified and settings.model_source == "conservative"
    # Nothing of the project's twin (modes 26..31 Hz) in the defaults.
    assert len(set(settings.filters)) == 1
    assert settings.filters[0].mode_frequency_hz >= 200.0
    assert settings.gate == pytest.approx(stats.chi2.ppf(1 - 1e-9, 1))
    assert EstimatorSettings(gate_probability=None).gate == np.inf
    P0 = settings.P0(("x_m", "v_m", "a_m", "e", "b_a"))
    np.testing.assert_allclose(np.sqrt(np.diag(P0)), [3e-6, 1e-4, 1e-2, 1e-5, 3e-3])


def test_one_spec_stands_for_six() -> None:
    one = EstimatorSettings().filters[0]
    assert EstimatorSettings(filters=one).filters == (one,) * 6  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"accel_units": "mV"}, r"accel_units: 'mV'; expected one of"),
        ({"gate_probability": 1.5}, r"gate_probability: 1.5; expected 0.5 < p < 1"),
        ({"max_rejections": 0}, r"max_rejections: 0; expected an int >= 1"),
        ({"initial_std": (("x_m", -1.0),)}, r"initial_std\['x_m'\]: -1.0; expected a finite std"),
        ({"filter_mode": "fast"}, r"filter_mode: 'fast'; expected 'full' or 'steady'"),
        ({"filters": ()}, r"filters: expected one StrutModelSpec or six"),
    ],
)
def test_bad_fields_are_named(changes: dict, message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        EstimatorSettings(**changes)


def test_from_config_takes_sensors_estimator_and_per_strut_models(tmp_path: Path) -> None:
    path = tmp_path / "machine.toml"
    path.write_text(
        "[sensors.accelerometer.strut3]\nbias_m_s2 = 0.02\n\n"
        "[estimator]\nmode_frequency_hz = 33.0\naccel_units = \"V\"\n"
        "model_source = \"identified on run.csv\"\n"
        "[estimator.initial_std]\nb_a = 0.005\n"
        "[estimator.strut5]\nmode_frequency_hz = 71.5\nmode_damping = 0.02\n"
    )
    settings = EstimatorSettings.from_config(load_config(path), coupling=False)
    assert settings.accelerometers[2].bias_m_s2 == 0.02
    assert settings.accelerometers[0].bias_m_s2 != 0.02
    assert [f.mode_frequency_hz for f in settings.filters] == [33.0] * 4 + [71.5, 33.0]
    assert settings.filters[4].mode_damping == 0.02
    assert settings.filters[0].mode_damping == EstimatorSettings().filters[0].mode_damping
    assert settings.accel_units == "V" and not settings.coupling and settings.identified
    assert dict(settings.initial_std)["b_a"] == 0.005
    assert dict(settings.initial_std)["x_m"] == dict(EstimatorSettings().initial_std)["x_m"]


def test_to_table_round_trips_through_a_model_file(tmp_path: Path) -> None:
    import tomllib

    filters = tuple(replace(EstimatorSettings().filters[0], mode_frequency_hz=20.0 + 10 * i)
                    for i in range(6))
    settings = EstimatorSettings(gate_probability=None).with_filters(filters, "identified on x")
    path = tmp_path / "machine.toml"
    path.write_text(tomli_w.dumps({"estimator": settings.to_table()}))
    assert tomllib.loads(path.read_text())["estimator"]["strut6"] == {"mode_frequency_hz": 70.0}
    assert EstimatorSettings.from_config(load_config(path)) == settings


def test_mode_range_for_all_struts_and_per_strut(tmp_path: Path) -> None:
    import tomllib

    path = tmp_path / "machine.toml"
    path.write_text("[estimator]\nmode_range_hz = [20.0, 400.0]\n"
                    "[estimator.strut3]\nmode_range_hz = [40.0, 500.0]\n")
    settings = EstimatorSettings.from_config(load_config(path))
    assert settings.mode_range_hz == ((20.0, 400.0),) * 2 + ((40.0, 500.0),) + ((20.0, 400.0),) * 3
    written = tmp_path / "again.toml"
    written.write_text(tomli_w.dumps({"estimator": settings.to_table()}))
    assert tomllib.loads(written.read_text())["estimator"]["strut3"] == {"mode_range_hz": [40.0, 500.0]}
    assert EstimatorSettings.from_config(load_config(written)) == settings


@pytest.mark.parametrize(("text", "message"), [
    ("[estimator]\nmode_range_hz = [30.0, 20.0]\n",
     r"estimator: EstimatorSettings.mode_range_hz \(strut 1\): \[30.0, 20.0\]; expected \[low, high\]"),
    ("[estimator.strut4]\nmode_range_hz = [0.0, 20.0]\n",
     r"mode_range_hz \(strut 4\): \[0.0, 20.0\]; expected \[low, high\] in Hz with 0 < low < high"),
    ("[estimator]\nmode_frequncy_hz = 3.0\n", r"estimator.mode_frequncy_hz: unknown key"),
    ("[estimator.strut7]\nmode_frequency_hz = 3.0\n", r"estimator.strut7: unknown key; strut tables"),
    ("[estimator.strut2]\nmode_frequency_hz = -3.0\n",
     r"estimator.strut2: StrutModelSpec.mode_frequency_hz: -3.0"),
    ("[estimator]\ngate_probability = 2.0\n", r"estimator: .*gate_probability: 2.0"),
    ("[filter]\nq_jerk = 1.0\n", r"filter: unknown section; the single-strut bed's \[filter\] is now"),
])
def test_bad_estimator_tables_name_the_key(tmp_path: Path, text: str, message: str) -> None:
    path = tmp_path / "machine.toml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=message):
        load_config(path)


def test_a_model_file_without_identified_models_is_refused_as_a_model(tmp_path: Path) -> None:
    from hexapod.pipeline.identify import settings_with_model

    path = tmp_path / "machine.toml"
    path.write_text("[estimator]\nmode_frequency_hz = 40.0\n")  # still model_source = conservative
    with pytest.raises(ConfigError, match=r"model: its \[estimator\] model_source is 'conservative'"):
        settings_with_model(EstimatorSettings(), path)
