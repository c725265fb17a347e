"""Single-strut recording reader."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from hexapod.errors import DataError
from hexapod.io.strut_recording import read_strut_recording


def test_reads_required_and_optional_columns(tmp_path: Path) -> None:
    path = tmp_path / "rec.csv"
    path.write_text("t,encoder,accel,temperature\n0,0.0,0.01,22\n0.001,1e-6,nan,22\n")
    rec = read_strut_recording(path)
    np.testing.assert_array_equal(rec.t, [0.0, 0.001])
    assert np.isnan(rec.accel[1])
    assert rec.reference is None and rec.temperature is not None


def test_npz_round(tmp_path: Path) -> None:
    path = tmp_path / "rec.npz"
    np.savez(path, t=np.arange(3.0), encoder=np.zeros(3), accel=np.ones(3), reference=np.zeros(3))
    assert read_strut_recording(path).reference is not None


@pytest.mark.parametrize("text, match", [
    ("t,encoder\n0,0\n", "missing column 'accel'"),
    ("t,encoder,accel,temprature\n0,0,0,22\n", "unknown column 'temprature'"),
    ("t,encoder,accel\nnan,0,0\n", r"row 1, column 't'"),
])
def test_bad_recording(tmp_path: Path, text: str, match: str) -> None:
    path = tmp_path / "rec.csv"
    path.write_text(text)
    with pytest.raises(DataError, match=match):
        read_strut_recording(path)
