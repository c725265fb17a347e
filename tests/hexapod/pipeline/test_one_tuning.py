"""One tuning, one source of truth: a model file through --config runs the same estimator.

The defect this guards against: ``EstimatorSettings()`` and
``EstimatorSettings.from_config(load_config(FILE))`` used to differ, so a file
that changed only the geometry made the TCP covariance ~6x over-confident
(mean NEES 5.2 -> 32.9).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from hexapod.cli.main import main
from hexapod.config import load_config
from hexapod.geometry import HexapodGeometry
from hexapod.io import read_results, write_recording
from hexapod.model import Hexapod
from hexapod.pipeline import EstimatorSettings, accuracy, nees_interval
from hexapod.twin.hexapod_twin import TwinRun

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib
import tomli_w


def test_shipped_settings_are_the_settings_of_the_shipped_file() -> None:
    assert EstimatorSettings.from_config(load_config()) == EstimatorSettings()


def test_identified_model_through_config_gives_the_same_honest_estimate(
        hexapod: Hexapod, short_run: TwinRun, tmp_path: Path,
        capsys: pytest.CaptureFixture[str]) -> None:
    rec_path = write_recording(tmp_path / "rec.csv", short_run.recording)
    model = tmp_path / "machine.toml"
    assert main(["identify", str(rec_path), "--out", str(model)]) == 0
    # The same model file, also stating the machine's geometry (what a user's file does).
    with_geometry = tmp_path / "with_geometry.toml"
    tables = tomllib.loads(model.read_text())
    tables["geometry"] = HexapodGeometry.default().to_dict()
    with_geometry.write_text(tomli_w.dumps(tables))
    outs = {}
    for name, option in (("model", ["--model", str(model)]),
                         ("config", ["--config", str(with_geometry)])):
        out = tmp_path / f"{name}.csv"
        assert main(["estimate", str(rec_path), "--out", str(out), *option]) == 0
        outs[name] = read_results(out)
    capsys.readouterr()
    a, b = outs["model"], outs["config"]
    np.testing.assert_array_equal(a.poses, b.poses)
    np.testing.assert_array_equal(a.covariances, b.covariances)
    # ... and that estimate is honest: its mean NEES is inside the interval of one run.
    fit = accuracy(a.poses, short_run.recording.reference, a.covariances, skip=200)
    lo, hi = nees_interval(6, 1)
    assert lo <= fit.nees_mean <= hi


def test_a_long_recording_is_identified_on_its_most_excited_window() -> None:
    from hexapod.io.recording import Recording
    from hexapod.pipeline.identify import excited_window

    # Gentle moves all along, a fast one at 70-80 s: the window holds the fast one
    # and starts at the rest before it (identification takes the bias from it).
    t = np.arange(100_000) * 1e-3
    enc = np.full((len(t), 6), 1.1)
    for a, b, amplitude, hz in ((5.0, 60.0, 2e-3, 0.5), (70.0, 80.0, 1e-3, 3.0)):
        moving = (t >= a) & (t < b)
        enc[moving] += amplitude * np.sin(2 * np.pi * hz * (t[moving] - a))[:, None]
    rec = Recording(t=t, encoders=enc, accels=np.zeros_like(enc), source="long")
    window = excited_window(rec, 20.0)
    assert window.stop - window.start == 20_000
    assert 60_000 <= window.start <= 70_000 and window.stop >= 80_000
    assert excited_window(rec, 200.0) == slice(0, len(t))
