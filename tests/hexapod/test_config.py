"""The one TOML config: defaults, overrides, per-strut tables and key-naming errors."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from estimation.filters import StrutModelSpec
from estimation.sensors.accelerometer import AccelerometerSpec
from hexapod.config import load_config
from hexapod.errors import ConfigError
from hexapod.pipeline.settings import EstimatorSettings


def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "user.toml"
    path.write_text(text)
    return path


def test_default_config_is_the_paper_bed() -> None:
    config = load_config()
    assert config.accelerometer == AccelerometerSpec.kistler_8304b2()
    assert config.strut_bed.model == StrutModelSpec()
    assert len(config.accelerometers) == len(config.encoders) == 6
    assert config.twin.move.stroke_m == 0.3
    assert config.strut_bed.accel_units == "m/s2"


def test_user_file_overrides_only_its_keys(tmp_path: Path) -> None:
    config = load_config(_write(tmp_path, "[strut_bed]\nq_jerk = 7.0\n[twin.move]\nstroke_m = 0.1\n"))
    assert config.strut_bed.model.q_jerk == 7.0
    assert config.strut_bed.model.mode_frequency_hz == StrutModelSpec().mode_frequency_hz
    assert config.twin.move.stroke_m == 0.1


def test_per_strut_override(tmp_path: Path) -> None:
    text = "[sensors.accelerometer.strut3]\nbias_m_s2 = 0.05\n"
    config = load_config(_write(tmp_path, text))
    assert config.accelerometers[2].bias_m_s2 == 0.05
    assert config.accelerometers[0].bias_m_s2 == AccelerometerSpec.kistler_8304b2().bias_m_s2


def test_gate_can_be_switched_off(tmp_path: Path) -> None:
    config = load_config(_write(tmp_path, "[strut_bed]\ngate_probability = false\n"))
    assert config.strut_bed.gate_probability is None


@pytest.mark.parametrize("text, match", [
    ("[strut_bed]\nq_jrk = 1.0\n", r"strut_bed.q_jrk: unknown key"),
    ("[strut_bed]\nq_jerk = -1.0\n", r"strut_bed: StrutModelSpec.q_jerk: -1.0"),
    ("[strut_bed]\naccel_units = \"mV\"\n", r"strut_bed.accel_units: 'mV'"),
    ("[sensors.accelerometer]\nrange_g = 0\n", r"sensors.accelerometer.*range_g"),
    ("[sensors.encoder.strut7]\nnoise_m = 1e-7\n", r"sensors.encoder.strut7: unknown strut"),
    ("[sensors.laser]\nx = 1\n", r"sensors.laser: unknown sensor"),
    ("[filtre]\n", r"filtre: unknown section"),
    ("[twin.move]\nstroke_m = 0\n", r"twin.move.*stroke_m"),
    ("[strut_bed\n", r"not valid TOML"),
])
def test_bad_config_names_the_key(tmp_path: Path, text: str, match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        load_config(_write(tmp_path, text))


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="no such config file"):
        load_config(tmp_path / "nope.toml")


def test_the_strut_bed_gates_as_the_six_strut_estimator() -> None:
    # One rule: the single-strut bed and the six-strut estimator gate each channel alike.
    config = load_config(None)
    assert config.strut_bed.gate_probability == EstimatorSettings.from_config(config).gate_probability


@pytest.mark.parametrize("text, message", [
    ("[estimator]\nmode_frequency_hz = true\n", "estimator.mode_frequency_hz: True; expected a number"),
    ("[estimator]\nq_jerk = \"fast\"\n", "estimator.q_jerk: 'fast'; expected a number"),
    ("[sensors.encoder]\nresolution_m = true\n", "sensors.encoder.resolution_m: True; expected a number"),
    ("[strut_bed]\nmode_damping = \"0.05\"\n", "strut_bed.mode_damping: '0.05'; expected a number"),
])
def test_a_value_of_the_wrong_type_names_its_key(tmp_path, text: str, message: str) -> None:
    # A bool is an int to Python and float("fast") names no key: both were let through or
    # reported without the key.
    path = tmp_path / "m.toml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=re.escape(message)):
        load_config(path)
