"""The model file's description of the encoder columns is applied at the edge of `estimate`."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import tomli_w

from estimation.compensation import EncoderCompensation
from hexapod.cli.main import main
from hexapod.config import load_config
from hexapod.errors import ConfigError
from hexapod.geometry import HexapodGeometry
from hexapod.io import read_recording, read_results, write_recording


def _estimate(recording: Path, out: Path, *options: str) -> np.ndarray:
    assert main(["estimate", str(recording), "--out", str(out), "--no-identify", *options]) == 0
    return read_results(out).poses


def test_length_changes_in_mm_declared_in_the_model_file_give_the_same_poses(
        session_recording: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    rec = read_recording(session_recording)
    neutral = HexapodGeometry.default().home_lengths
    relative = write_recording(tmp_path / "rel.csv",
                               replace(rec, encoders=(rec.encoders - neutral) * 1e3))
    model = tmp_path / "machine.toml"
    model.write_text(tomli_w.dumps({"actuators": {"kind": "relative", "units": "mm",
                                                  "reference_m": neutral.tolist()}}))
    expected = _estimate(session_recording, tmp_path / "a.csv")
    got = _estimate(relative, tmp_path / "b.csv", "--config", str(model))
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-12)
    assert "readings converted from relative (mm)" in capsys.readouterr().err


def test_compensation_and_offsets_of_the_model_file_correct_the_encoders(
        session_recording: Path, tmp_path: Path) -> None:
    offsets = [10e-6, -5e-6, 0.0, 2e-6, 0.0, -8e-6]
    comp = EncoderCompensation(backlash_m=0.0, method="reference", source="test").to_dict()
    model = tmp_path / "machine.toml"
    model.write_text(tomli_w.dumps({
        "compensation": {f"strut{i}": comp for i in range(1, 7)},
        "calibration": {"length_offsets_m": offsets}}))
    rec = read_recording(session_recording)
    shifted = write_recording(tmp_path / "shifted.csv",
                              replace(rec, encoders=rec.encoders + np.array(offsets)))
    expected = _estimate(shifted, tmp_path / "a.csv")
    got = _estimate(session_recording, tmp_path / "b.csv", "--config", str(model))
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-12)


@pytest.mark.parametrize(("tables", "message"), [
    ({"compensation": {"strut1": {}}}, r"compensation.strut2: missing; expected all six"),
    ({"compensation": {"strut9": {}}}, r"compensation.strut9: unknown table"),
    ({"calibration": {"length_offsets_m": [1.0, 2.0]}}, r"calibration.length_offsets_m: \[1.0, 2.0\]"),
    ({"actuators": {"kind": "furlongs"}}, r"actuators.kind: 'furlongs'; expected one of"),
])
def test_bad_tables_are_refused_when_the_file_is_read(tmp_path: Path, tables: dict,
                                                      message: str) -> None:
    path = tmp_path / "machine.toml"
    path.write_text(tomli_w.dumps(tables))
    with pytest.raises(ConfigError, match=message):
        load_config(path)


def test_the_api_applies_the_model_files_edge_in_run_and_in_step(
        session_recording: Path, tmp_path: Path) -> None:
    import warnings

    from hexapod.model import Hexapod
    from hexapod.pipeline import PoseEstimator

    rec = read_recording(session_recording)
    neutral = HexapodGeometry.default().home_lengths
    model = tmp_path / "machine.toml"
    model.write_text(tomli_w.dumps({"actuators": {"kind": "relative", "units": "mm",
                                                  "reference_m": neutral.tolist()}}))
    relative = replace(rec, encoders=(rec.encoders - neutral) * 1e3)
    hexapod = Hexapod.default()
    expected = PoseEstimator(hexapod).run(rec, identify=False)
    config = load_config(model)
    batch = PoseEstimator(hexapod, config).run(relative, identify=False)
    np.testing.assert_allclose(batch.poses, expected.poses, rtol=0, atol=1e-12)
    stream = PoseEstimator(hexapod, config, dt=relative.dt)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the conservative model's warning
        last = [stream.step(relative.t[k], relative.encoders[k], relative.accels[k],
                            relative.temperatures[k]) for k in range(len(relative))][-1]
    np.testing.assert_allclose(last.lengths, expected.lengths[-1], rtol=0, atol=1e-12)
