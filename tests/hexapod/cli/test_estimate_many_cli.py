"""`hexapod estimate FOLDER --out FOLDER`: many recordings, one result each, failures by name."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from hexapod.cli.main import main
from hexapod.io import read_results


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


def test_options_of_one_recording_are_refused_for_many(session_recording: Path, tmp_path: Path,
                                                        capsys: pytest.CaptureFixture[str]) -> None:
    status = main(["estimate", str(session_recording.parent / "*.csv"), "--out", str(tmp_path),
                   "--model", "m.toml"])
    assert status == 2
    assert "--model: not available with many recordings" in capsys.readouterr().err
