"""The calibration job on simulated commissioning runs: file checks, validation, budget before/after."""

from __future__ import annotations

import numpy as np
import pytest

from hexapod.budget.spec import sensor_sources
from hexapod.calibration import InstrumentNoise, calibrate_machine, check_reference, read_reference
from hexapod.calibration.validation import budget_comparison, held_out, iso_rows, simulate_reference
from hexapod.errors import DataError
from hexapod.geometry import HexapodGeometry
from hexapod.io.tables import write_table_atomic
from hexapod.twin.instruments import LaserTracker, StrutInterferometer
from hexapod.twin.true_machine import random_true_machine
from hexapod.workspace import DEFAULT_WORKSPACE

GEOMETRY = HexapodGeometry.default()


def _run(seed: int, n: int = 45, tracker: LaserTracker | None = None):
    rng = np.random.default_rng(seed)
    machine = random_true_machine(GEOMETRY, rng)
    poses = DEFAULT_WORKSPACE.sample(GEOMETRY, n, rng)
    tracker = LaserTracker() if tracker is None else tracker
    return machine, simulate_reference(machine, GEOMETRY, poses, tracker, 0.5e-6, rng), rng


def test_calibration_removes_the_geometry_error_and_the_budget_share():
    machine, data, rng = _run(10)
    instrument = InstrumentNoise(position_std_m=5e-6 + 2e-6 * 2.5)  # tracker std at ~2.5 m
    result = calibrate_machine(GEOMETRY, data, instrument)
    ho = held_out(machine, GEOMETRY, result.parameters, DEFAULT_WORKSPACE.sample(GEOMETRY, 60, rng),
                  0.5e-6, rng)
    assert ho.rms_before > 40e-6
    assert ho.rms_after < 1.5 * np.sqrt(3) * instrument.position_std_m
    comparison = budget_comparison(GEOMETRY, sensor_sources(), result.covariance, positions_only=True)
    assert comparison.geometry_share(comparison.before) > 0.4
    assert comparison.geometry_share(comparison.after) < 0.10
    names = [row["source"] for row in comparison.rows()]
    assert "calibrated_geometry" in names and names[-1] == "combined"
    # ISO 9283 on the true machine: pose accuracy falls to the instrument's level, repeatability
    # (encoder noise only) is the model's business not at all
    rows = {r["figure"]: r for r in iso_rows(machine, GEOMETRY, result.parameters, encoder_std_m=0.5e-6,
                                             n_cycles=5)}
    for k in range(1, 6):
        ap = rows[f"ISO 9283 P{k} AP"]
        assert ap["after_um"] < min(0.5 * ap["before_um"], 3 * 1e6 * instrument.position_std_m)
        rp = rows[f"ISO 9283 P{k} RP"]
        assert rp["after_um"] == pytest.approx(rp["before_um"], rel=0.2)
    assert rows["ISO 230-2 x E"]["after_um"] < rows["ISO 230-2 x E"]["before_um"]


def test_instruments_are_seeded_and_sized_as_specified():
    tracker = LaserTracker(std_m=5e-6, ppm=2.0, station_m=(2.0, 0.0, 1.0), orientation_std_rad=1e-5)
    tcp = np.tile([0.0, 0.0, 1.1, 0.0, 0.0, 0.0, 1.0], (4000, 1))
    a = tracker.measure(tcp, np.random.default_rng(0))
    b = tracker.measure(tcp, np.random.default_rng(0))
    np.testing.assert_array_equal(a, b)
    expected = 5e-6 + 2e-6 * np.hypot(2.0, 0.1)
    assert np.std(a[:, 0]) == pytest.approx(expected, rel=0.05)  # 4000 draws: 1.1 % std error
    np.testing.assert_allclose(np.linalg.norm(a[:, 3:], axis=1), 1.0)
    lengths = np.linspace(1.0, 1.1, 1000)[:, None] * np.ones(6)
    read = StrutInterferometer(std_m=0.0, ppm=1.1).measure(lengths, np.random.default_rng(1))
    assert np.max(np.abs(read - (lengths - lengths[0]))) < 1.1e-6 * 0.1 * 5


def _write(tmp_path, encoders, reference, name="ref.csv"):
    cols = {f"enc{i + 1}": encoders[:, i] for i in range(6)}
    names = ("ref_x", "ref_y", "ref_z", "ref_qx", "ref_qy", "ref_qz", "ref_qw")
    for k, c in enumerate(names[:reference.shape[1]]):
        cols[c] = reference[:, k]
    return write_table_atomic(tmp_path / name, cols)


def test_reference_file_round_trip_and_refusals(tmp_path):
    _, data, _ = _run(11, n=20, tracker=LaserTracker(orientation_std_rad=2e-5))
    path = _write(tmp_path, data.encoders, data.reference)
    read = read_reference(path, GEOMETRY)
    np.testing.assert_array_equal(read.reference, data.reference)
    assert read_reference(path, GEOMETRY, positions_only=True).reference.shape == (20, 3)
    enc = data.encoders.copy()
    enc[3, 2] = np.nan
    with pytest.raises(DataError, match="row 4, column enc3"):
        read_reference(_write(tmp_path, enc, data.reference, "nan.csv"), GEOMETRY)
    enc = data.encoders.copy()
    enc[7] = enc[2]
    with pytest.raises(DataError, match="duplicated poses \\(rows 3 and 8\\)"):
        check_reference(enc, data.reference, GEOMETRY)
    with pytest.raises(DataError, match="millimetres"):
        check_reference(1000 * data.encoders, 1000 * data.reference, GEOMETRY)
    with pytest.raises(DataError, match="millimetres"):
        check_reference(data.encoders, 1000 * data.reference, GEOMETRY)
    with pytest.raises(DataError, match="missing column"):
        read_reference(write_table_atomic(tmp_path / "bad.csv", {"enc1": data.encoders[:, 0]}), GEOMETRY)
