"""`hexapod estimate FOLDER --out FOLDER`: many recordings, one result each, failures by name."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from hexapod.cli.main import main
from hexapod.io import read_recording, read_results


def test_a_folder_of_recordings_gives_one_result_each_and_names_the_bad_one(
        session_recording: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    inputs = tmp_path / "runs"
    inputs.mkdir()
    for name in ("a.csv", "b.csv"):
        shutil.copy(session_recording, inputs / name)
    (inputs / "broken.csv").write_text("t,enc1\n0,1\n")
    out = tmp_path / "poses"
    status = main(["estimate", str(inputs), "--out", str(out), "--processes", "1"])
    text = capsys.readouterr().out
    assert status == 2  # one file failed; the others were estimated
    assert "broken.csv" in text and "DataError" in text
    a, b = read_results(out / "a.csv"), read_results(out / "b.csv")
    np.testing.assert_array_equal(a.poses, b.poses)
    assert not (out / "broken.csv").exists()


def test_a_folder_honours_the_options_of_one_recording(session_recording: Path, tmp_path: Path,
                                                       capsys: pytest.CaptureFixture[str]) -> None:
    # The same service runs a file and a folder: a folder in ms and mm, told so, gives
    # what the file in s and m gives (the units were once silently ignored for folders).
    columns = read_recording(session_recording).to_columns()
    columns["t"] = columns["t"] * 1e3
    for i in range(1, 7):
        columns[f"enc{i}"] = columns[f"enc{i}"] * 1e3
    inputs = tmp_path / "runs"
    inputs.mkdir()
    names = list(columns)
    np.savetxt(inputs / "scaled.csv", np.column_stack([columns[n] for n in names]),
               delimiter=",", header=",".join(names), comments="", fmt="%.17g")
    options = ["--no-identify", "--no-coupling"]
    assert main(["estimate", str(inputs), "--out", str(tmp_path / "many"), "--processes", "1",
                 "--time-units", "ms", "--length-units", "mm", *options]) == 0
    assert main(["estimate", str(session_recording), "--out", str(tmp_path / "one.csv"),
                 *options]) == 0
    capsys.readouterr()
    many, one = read_results(tmp_path / "many" / "scaled.csv"), read_results(tmp_path / "one.csv")
    np.testing.assert_allclose(many.t, one.t, rtol=0, atol=1e-12)
    # Lengths scaled by 1e-3 and back round at 1e-16 m; the estimate moves by as little.
    np.testing.assert_allclose(many.poses, one.poses, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(many.flags, one.flags)


def test_a_folder_refuses_a_missing_model_file_before_any_work(
        session_recording: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    status = main(["estimate", str(session_recording.parent / "*.csv"), "--out",
                   str(tmp_path / "out"), "--model", str(tmp_path / "m.toml")])
    assert status == 2
    assert "m.toml" in capsys.readouterr().err
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())


def test_a_folder_with_a_model_file_runs_its_struts_models(session_recording: Path, tmp_path: Path,
                                                           capsys: pytest.CaptureFixture[str]) -> None:
    machine = tmp_path / "machine.toml"
    assert main(["identify", str(session_recording), "--out", str(machine)]) == 0
    inputs = tmp_path / "runs"
    inputs.mkdir()
    shutil.copy(session_recording, inputs / "a.csv")
    assert main(["estimate", str(inputs), "--out", str(tmp_path / "many"), "--processes", "1",
                 "--model", str(machine)]) == 0
    assert main(["estimate", str(session_recording), "--out", str(tmp_path / "one.csv"),
                 "--model", str(machine)]) == 0
    capsys.readouterr()
    np.testing.assert_array_equal(read_results(tmp_path / "many" / "a.csv").poses,
                                  read_results(tmp_path / "one.csv").poses)
