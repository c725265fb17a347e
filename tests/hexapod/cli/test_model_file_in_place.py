"""A machine's model file grows in place through commissioning: `--out` may be the `--config`."""

from __future__ import annotations

from pathlib import Path

import pytest
import tomllib

from hexapod.cli.main import main


def test_identify_updates_the_model_file_in_place_keeping_what_it_does_not_learn(
        session_recording: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    machine = tmp_path / "machine.toml"
    before = '[calibration]\nlength_offsets_m = [1e-5, 0.0, 0.0, 0.0, 0.0, -1e-5]\n'
    machine.write_text(before)
    status = main(["identify", str(session_recording), "--out", str(machine),
                   "--config", str(machine)])
    captured = capsys.readouterr()
    assert status == 0, captured.err
    assert "updated in place" in captured.err
    tables = tomllib.loads(machine.read_text())
    assert tables["calibration"]["length_offsets_m"][0] == 1e-5  # kept
    assert tables["estimator"]["model_source"] != "conservative"  # learnt
    assert (tmp_path / "machine.toml.bak").read_text() == before


def test_compensate_grows_the_identified_file_in_place(session_recording: Path, tmp_path: Path,
                                                       capsys: pytest.CaptureFixture[str]) -> None:
    # The README's commissioning order: identify, then compensate into the same file.
    machine = tmp_path / "machine.toml"
    assert main(["identify", str(session_recording), "--out", str(machine)]) == 0
    identified = tomllib.loads(machine.read_text())["estimator"]
    status = main(["compensate", str(session_recording), "--out", str(machine),
                   "--config", str(machine)])
    captured = capsys.readouterr()
    assert status == 0, captured.err
    tables = tomllib.loads(machine.read_text())
    assert tables["estimator"] == identified and "compensation" in tables
