"""Tests of ``hexapod simulate`` and ``hexapod estimate``: files, table, bad input."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from hexapod.cli.main import main
from hexapod.io import (
    COVARIANCE_COLUMNS,
    RESULT_COLUMNS,
    read_metadata,
    read_recording,
    read_results,
    read_table,
    write_table_atomic,
)


@pytest.fixture()
def recording_csv(session_recording: Path) -> Path:
    """The session's small simulated recording (conftest)."""
    return session_recording


def test_simulate_writes_a_valid_recording(recording_csv: Path) -> None:
    rec = read_recording(recording_csv)
    assert rec.reference is not None and rec.temperatures is not None
    assert 1000 < len(rec) < 3000
    np.testing.assert_allclose(np.diff(rec.t), 1e-3, rtol=1e-9)


def test_estimate_writes_results_and_prints_the_table(
    recording_csv: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "poses.csv"
    assert main(["estimate", str(recording_csv), "--out", str(out), "--smooth"]) == 0
    text = capsys.readouterr().out
    # No model file: the struts are identified on the recording and the table printed.
    assert text.startswith("identified on ") and "strut 6" in text
    for row in ("encoder only (FK)", "fused, causal", "fused, smoothed", "TCP NEES"):
        assert row in text
    assert "no coupling" not in text  # the ablation runs only when asked
    extra = read_metadata(out)["extra"]
    assert extra["model_source"].startswith("identified on ")
    assert set(extra["identification"]) == {f"strut{i}" for i in range(1, 7)}
    assert list(read_table(out)) == [*RESULT_COLUMNS, *COVARIANCE_COLUMNS]
    results = read_results(out)
    assert len(results) == len(read_recording(recording_csv))
    assert np.isfinite(results.poses).all() and (results.stds > 0).all()
    assert sorted(tmp_path.iterdir()) == [out, out.with_name("poses.csv.json")]  # no temporary file left
    assert main(["estimate", str(recording_csv), "--out", str(out), "--ablation",
                 "--no-identify"]) == 0
    text = capsys.readouterr().out
    assert "fused, causal, no coupling" in text and "identified on" not in text


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda c: c.__setitem__("enc2", np.where(np.arange(c["t"].size) == 4, np.nan, c["enc2"])),
         r"bad\.csv: row 5, column 'enc2': nan sample"),
        (lambda c: c.pop("acc6"), r"bad\.csv: column\(s\) \['acc6'\] missing"),
        (lambda c: c.__setitem__("t", np.where(np.arange(c["t"].size) == 9, c["t"][7], c["t"])),
         r"bad\.csv: row 10, column 't': .*time goes backwards"),
    ],
)
def test_bad_recording_exits_2_with_one_line(
    recording_csv: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str], change, message: str
) -> None:  # type: ignore[no-untyped-def]
    columns = dict(read_table(recording_csv))
    change(columns)
    bad = write_table_atomic(tmp_path / "bad.csv", columns)
    out = tmp_path / "poses.csv"
    assert main(["estimate", str(bad), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert err.startswith("hexapod estimate: error: ")
    import re

    assert re.search(message, err)
    assert not out.exists()


def test_estimate_without_a_reference_streams_the_run_to_the_file(
        recording_csv: Path, tmp_path: Path) -> None:
    # No reference, causal: written chunk by chunk, the numbers of PoseEstimator.run.
    from hexapod.io.recording import Recording
    from hexapod.model import Hexapod
    from hexapod.pipeline import PoseEstimator
    from hexapod.pipeline.results import write_trajectory

    rec = read_recording(recording_csv)
    bare = tmp_path / "bare.csv"
    cols = {k: v for k, v in read_table(recording_csv).items() if not k.startswith("ref_")}
    write_table_atomic(bare, cols)
    out = tmp_path / "poses.csv"
    assert main(["estimate", str(bare), "--out", str(out)]) == 0
    got = read_results(out)
    unreferenced = Recording(t=rec.t, encoders=rec.encoders, accels=rec.accels,
                             temperatures=rec.temperatures, source=str(bare))
    want = PoseEstimator(Hexapod.default()).run(unreferenced)
    whole = write_trajectory(tmp_path / "whole.csv", want, None)
    assert out.read_bytes() == whole.read_bytes()
    assert len(got.t) == len(rec)
    assert read_metadata(out)["extra"]["model_source"].startswith("identified")
