"""The viewer draws the true (tilted) ellipsoid from a result file's full covariance."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from hexapod.io import read_table, write_results, write_table_atomic
from hexapod.viewer.playback import load_playback
from hexapod.viewer.scene import position_ellipsoid


def _correlated(seed: int = 8) -> np.ndarray:
    rng = np.random.default_rng(seed)
    factor = rng.normal(size=(6, 6)) * np.array([20e-6, 30e-6, 10e-6, 20e-6, 10e-6, 5e-6])
    return factor @ factor.T


def _write(path: Path, hexapod, tools, covariance: np.ndarray, *, full: bool) -> None:  # type: ignore[no-untyped-def]
    t, _, _ = tools.write_result_file(path, hexapod, n=20)
    table = read_table(path)
    stds = np.tile(np.sqrt(np.diag(covariance)), (len(t), 1))
    write_results(path, t, np.column_stack([table[n] for n in ("x", "y", "z", "qx", "qy", "qz", "qw")]),
                  stds, np.column_stack([table[f"l{i}"] for i in range(1, 7)]), table["flags"],
                  covariances=np.tile(covariance, (len(t), 1, 1)) if full else None)


def test_full_covariance_gives_the_tilted_ellipsoid(tmp_path: Path, hexapod, tools) -> None:  # type: ignore[no-untyped-def]
    covariance = _correlated()
    _write(tmp_path / "r.csv", hexapod, tools, covariance, full=True)
    playback = load_playback(tmp_path / "r.csv", geometry=hexapod.geometry)
    np.testing.assert_allclose(playback.covariances[3], covariance, rtol=1e-12)
    shape = position_ellipsoid(playback.covariances[3], n_sigma=2.0, scale=1.0)
    values = np.linalg.eigvalsh(covariance[:3, :3])
    # Semi-axes are 2σ along the principal axes of the position block, not along x, y, z.
    np.testing.assert_allclose(np.sort(shape.radii), np.sort(2.0 * np.sqrt(values)), rtol=1e-9)
    off_axis = np.abs(shape.rotation) < 0.99
    assert off_axis.all(axis=0).any()  # at least one principal axis is tilted from every base axis
    recovered = shape.rotation @ np.diag((shape.radii / 2.0) ** 2) @ shape.rotation.T
    np.testing.assert_allclose(recovered, covariance[:3, :3], rtol=1e-9, atol=1e-20)


def test_old_file_falls_back_to_the_diagonal(tmp_path: Path, hexapod, tools) -> None:  # type: ignore[no-untyped-def]
    covariance = _correlated()
    _write(tmp_path / "r.csv", hexapod, tools, covariance, full=False)
    playback = load_playback(tmp_path / "r.csv", geometry=hexapod.geometry)
    np.testing.assert_allclose(playback.covariances[3], np.diag(np.diag(covariance)), rtol=1e-12)


def test_nan_covariance_on_a_row_with_a_pose_is_named(tmp_path: Path, hexapod, tools) -> None:  # type: ignore[no-untyped-def]
    import pytest

    from hexapod.errors import DataError

    _write(tmp_path / "r.csv", hexapod, tools, _correlated(), full=True)
    table = read_table(tmp_path / "r.csv")
    table["c_y_rz"][4] = np.nan
    write_table_atomic(tmp_path / "r.csv", table)
    with pytest.raises(DataError, match=r"row 5, column 'c_y_rz': NaN on a row not flagged NO_POSE"):
        load_playback(tmp_path / "r.csv", geometry=hexapod.geometry)
