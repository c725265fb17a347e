"""``hexapod calibrate``: a reference file in, a machine file the config loader reads out."""

from __future__ import annotations

import numpy as np
import tomllib

from hexapod.calibration.validation import simulate_reference, static_readings, tcp_errors
from hexapod.cli.main import main
from hexapod.config import load_config
from hexapod.geometry import HexapodGeometry
from hexapod.io.tables import write_table_atomic
from hexapod.twin.instruments import LaserTracker
from hexapod.twin.true_machine import random_true_machine
from hexapod.workspace import DEFAULT_WORKSPACE
from kinematics.calibration_model import KinematicParameters

GEOMETRY = HexapodGeometry.default()


def _reference(tmp_path, n=40, seed=0):
    rng = np.random.default_rng(seed)
    machine = random_true_machine(GEOMETRY, rng)
    data = simulate_reference(machine, GEOMETRY, DEFAULT_WORKSPACE.sample(GEOMETRY, n, rng),
                              LaserTracker(orientation_std_rad=2e-5), 0.5e-6, rng)
    names = ("ref_x", "ref_y", "ref_z", "ref_qx", "ref_qy", "ref_qz", "ref_qw")
    cols = {f"enc{i + 1}": data.encoders[:, i] for i in range(6)}
    cols.update({c: data.reference[:, k] for k, c in enumerate(names)})
    return machine, write_table_atomic(tmp_path / "reference.csv", cols)


def test_calibrate_writes_a_machine_file(tmp_path, capsys):
    machine, ref = _reference(tmp_path)
    out, urdf = tmp_path / "machine.toml", tmp_path / "machine.urdf"
    assert main(["calibrate", str(ref), "--out", str(out), "--urdf", str(urdf),
                 "--position-std-um", "10"]) == 0
    printed = capsys.readouterr().out
    assert "base anchors" in printed and str(out) in printed
    table = tomllib.loads(out.read_text())
    calibration = table["calibration"]
    assert calibration["n_poses"] == 40 and calibration["positions_only"] is False
    assert len(calibration["parameter_std"]) == len(calibration["parameter_names"]) == 48
    assert calibration["n_identifiable"] == 42  # 48 less the six platform-frame gauge freedoms
    # the loader reads the machine file back, [calibration] included
    config = load_config(out)
    loaded = config.geometry
    assert config.calibration["n_poses"] == 40
    # the written machine (geometry + length offsets) predicts held-out TCP positions of the true
    # machine within 1.5x the tracker's radial noise (anchors alone are not the test: a length
    # offset and its base anchor moved along the strut are only weakly separable)
    model = KinematicParameters(loaded.base_anchors, loaded.platform_anchors,
                                np.array(calibration["length_offsets_m"]), loaded.tcp_offset)
    rng = np.random.default_rng(9)
    poses = DEFAULT_WORKSPACE.sample(GEOMETRY, 40, rng)
    errors = tcp_errors(model, *static_readings(machine, poses, 0.0, rng), poses)
    assert np.sqrt(np.mean(np.sum(errors**2, axis=1))) < 1.5 * np.sqrt(3) * 10e-6
    assert urdf.is_file()


def test_calibrate_refuses_too_few_poses_with_a_message(tmp_path, capsys):
    _, ref = _reference(tmp_path, n=6)
    assert main(["calibrate", str(ref), "--out", str(tmp_path / "m.toml"), "--positions-only"]) == 2
    err = capsys.readouterr().err
    assert "6 poses give 18 equations for 39" in err
    assert not (tmp_path / "m.toml").exists()
