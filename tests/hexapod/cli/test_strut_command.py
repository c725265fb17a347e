"""``hexapod strut`` end to end on a twin recording."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from estimation.sensors.accelerometer import acceleration_to_volts
from hexapod.cli.main import main
from hexapod.io.tables import read_table, write_table_atomic
from hexapod.twin import MoveSpec, StrutBedSpec, simulate_strut_bed

BED = StrutBedSpec(move=MoveSpec(move_duration_s=0.6, rest_before_s=0.6, rest_between_s=0.2,
                                 rest_after_s=0.3))


@pytest.fixture(scope="module")
def recording(tmp_path_factory: pytest.TempPathFactory) -> Path:
    run = simulate_strut_bed(BED, seed=2)
    path = tmp_path_factory.mktemp("rec") / "strut.csv"
    write_table_atomic(path, {"t": run.t, "encoder": run.encoder, "accel": run.accel,
                              "temperature": run.temperature, "reference": run.laser})
    return path


def test_strut_command_writes_fused_columns_and_error_table(
        recording: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "fused.csv"
    assert main(["strut", str(recording), "--out", str(out)]) == 0
    table = read_table(out)
    assert list(table) == ["t", "position", "velocity", "acceleration", "position_std",
                           "velocity_std", "nis", "flags"]
    assert np.all(np.isfinite(table["position"]))
    text = capsys.readouterr().out
    assert "encoder alone" in text and "fused" in text
    rows = {line.split()[0]: float(line.split()[-2]) for line in text.splitlines()
            if line.startswith(("encoder", "fused"))}
    assert rows["fused"] < rows["encoder"]


def test_smooth_flag(recording: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "smooth.npz"
    assert main(["strut", str(recording), "--out", str(out), "--smooth"]) == 0
    assert "smoothed" in capsys.readouterr().out


def test_volts_without_config_fail_cleanly(recording: Path, tmp_path: Path,
                                          capsys: pytest.CaptureFixture[str]) -> None:
    table = read_table(recording)
    table["accel"] = acceleration_to_volts(table["accel"], BED.accelerometer)
    volts = tmp_path / "volts.csv"
    write_table_atomic(volts, table)
    out = tmp_path / "fused.csv"
    assert main(["strut", str(volts), "--out", str(out)]) == 2
    assert "volts read as m/s^2" in capsys.readouterr().err
    assert not out.exists()
    config = tmp_path / "volts.toml"
    config.write_text('[strut_bed]\naccel_units = "V"\n')
    assert main(["strut", str(volts), "--out", str(out), "--config", str(config)]) == 0
    assert out.exists()
