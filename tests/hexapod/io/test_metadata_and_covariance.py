"""Metadata beside the data, and the full pose covariance in result files."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from hexapod.errors import DataError
from hexapod.io import (
    COVARIANCE_COLUMNS,
    RESULT_COLUMNS,
    PoseFlag,
    read_metadata,
    read_results,
    read_table,
    write_results,
    write_table_atomic,
)
from hexapod.io.metadata import make_metadata


def _results(n: int = 8, seed: int = 3) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    quats = rng.normal(size=(n, 4))
    quats /= np.linalg.norm(quats, axis=1, keepdims=True)
    factors = rng.normal(size=(n, 6, 6)) * np.array([1e-5] * 3 + [1e-4] * 3)
    covariances = factors @ np.swapaxes(factors, 1, 2)  # symmetric positive definite, correlated
    return {"t": np.arange(n) * 1e-3, "poses": np.column_stack([rng.normal(size=(n, 3)), quats]),
            "lengths": 1.0 + rng.normal(size=(n, 6)) * 1e-3,
            "flags": np.array([0, int(PoseFlag.WARMUP)] * (n // 2)), "covariances": covariances}


@pytest.mark.parametrize("suffix", [".csv", ".npz"])
def test_full_covariance_round_trip(tmp_path: Path, suffix: str) -> None:
    r = _results()
    path = write_results(tmp_path / f"p{suffix}", r["t"], r["poses"], None, r["lengths"], r["flags"],
                         covariances=r["covariances"], command="hexapod estimate x", extra={"k": 1})
    assert list(read_table(path)) == [*RESULT_COLUMNS, *COVARIANCE_COLUMNS]
    back = read_results(path)
    assert back.full_covariance
    np.testing.assert_array_equal(back.covariances, r["covariances"])
    np.testing.assert_allclose(back.stds**2, np.diagonal(r["covariances"], axis1=1, axis2=2),
                               rtol=1e-12)
    meta = read_metadata(path)
    assert meta is not None and meta["command"] == "hexapod estimate x" and meta["extra"] == {"k": 1}
    assert meta["columns"]["c_x_rx"]["unit"] == "m*rad" and meta["columns"]["srz"]["unit"] == "rad"
    assert meta["flags"][str(int(PoseFlag.NO_POSE))] == "NO_POSE"


def test_covariance_columns_are_the_upper_triangle_in_order() -> None:
    assert len(COVARIANCE_COLUMNS) == 21
    assert COVARIANCE_COLUMNS[:7] == ("c_x_x", "c_x_y", "c_x_z", "c_x_rx", "c_x_ry", "c_x_rz", "c_y_y")
    assert COVARIANCE_COLUMNS[-1] == "c_rz_rz"


def test_old_file_without_covariance_gives_the_diagonal(tmp_path: Path) -> None:
    r = _results()
    stds = np.sqrt(np.diagonal(r["covariances"], axis1=1, axis2=2))
    path = write_results(tmp_path / "old.csv", r["t"], r["poses"], stds, r["lengths"], r["flags"])
    back = read_results(path)
    assert not back.full_covariance
    np.testing.assert_allclose(back.covariances, np.einsum("ni,ij->nij", stds**2, np.eye(6)))


def test_some_covariance_columns_missing_is_an_error(tmp_path: Path) -> None:
    r = _results()
    path = write_results(tmp_path / "p.csv", r["t"], r["poses"], None, r["lengths"], r["flags"],
                         covariances=r["covariances"])
    table = read_table(path)
    del table["c_y_rz"]
    write_table_atomic(path, table)
    with pytest.raises(DataError, match=r"covariance column\(s\) \['c_y_rz'\] missing; the 21 c_\* "
                                        r"columns come all or none"):
        read_results(path)


@pytest.mark.parametrize("change, match", [
    ({"covariances": np.zeros((8, 3, 3))}, r"covariances has shape \(8, 3, 3\); expected \(N, 6, 6\)"),
    ({"covariances": np.zeros((5, 6, 6))}, r"covariances has 5 rows; expected 8"),
    ({"covariances": None}, r"stds and covariances are both None"),
])
def test_bad_covariance_arguments(tmp_path: Path, change: dict, match: str) -> None:
    r = {**_results(), **change}
    with pytest.raises(DataError, match=match):
        write_results(tmp_path / "p.csv", r["t"], r["poses"], None, r["lengths"], r["flags"],
                      covariances=r["covariances"])
    assert list(tmp_path.iterdir()) == []


def test_the_sidecar_is_json_with_every_column(tmp_path: Path) -> None:
    meta = make_metadata("recording", {"t": ("s", "sample time")}, command="hexapod simulate")
    write_table_atomic(tmp_path / "r.csv", {"t": np.arange(2.0)}, metadata=meta)
    data = json.loads((tmp_path / "r.csv.json").read_text())
    assert set(data) == {"format", "format_version", "package", "version", "command", "columns",
                         "flags", "extra"}
    assert data["columns"] == {"t": {"unit": "s", "description": "sample time"}}
    assert (tmp_path / "r.csv").read_text().startswith("t\n")


def test_extra_must_be_json(tmp_path: Path) -> None:
    with pytest.raises(DataError, match=r"metadata: .*; expected plain JSON types"):
        make_metadata("results", {}, extra={"model": object()})
    with pytest.raises(DataError, match=r"metadata: .*; expected plain JSON types"):
        make_metadata("results", {}, extra={"q": float("nan")})


def test_a_broken_sidecar_is_named(tmp_path: Path) -> None:
    write_table_atomic(tmp_path / "r.csv", {"t": np.arange(2.0)})
    (tmp_path / "r.csv.json").write_text("[1, 2]")
    with pytest.raises(DataError, match=r"r\.csv\.json: a JSON list; expected an object"):
        read_metadata(tmp_path / "r.csv")
    (tmp_path / "r.csv.json").write_text("{oops")
    with pytest.raises(DataError, match=r"r\.csv\.json: not valid JSON"):
        read_metadata(tmp_path / "r.csv")
    (tmp_path / "r.csv.json").unlink()
    assert read_metadata(tmp_path / "r.csv") is None
