"""Tests of the CSV/npz column tables and their atomic writes."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from hexapod.errors import DataError
from hexapod.io import read_table, write_table_atomic


@pytest.mark.parametrize("suffix", [".csv", ".npz"])
def test_round_trip_is_exact(tmp_path: Path, suffix: str) -> None:
    rng = np.random.default_rng(1)
    columns = {"t": np.arange(5) * 1e-3, "enc1": rng.normal(size=5), "x": rng.normal(size=5) * 1e-7}
    path = write_table_atomic(tmp_path / f"a{suffix}", columns)
    back = read_table(path)
    assert list(back) == list(columns)
    for name, values in columns.items():
        np.testing.assert_array_equal(back[name], values)


def test_csv_comment_and_blank_lines_are_skipped(tmp_path: Path) -> None:
    path = tmp_path / "c.csv"
    path.write_text("# a comment\nt,a\n1,2\n\n3,4\n")
    table = read_table(path)
    np.testing.assert_array_equal(table["t"], [1.0, 3.0])
    np.testing.assert_array_equal(table["a"], [2.0, 4.0])


def test_bad_cell_names_file_row_and_column(tmp_path: Path) -> None:
    path = tmp_path / "bad.csv"
    path.write_text("t,enc1,enc2\n0,1,2\n0.001,1,oops\n")
    with pytest.raises(DataError, match=r"bad\.csv: row 2, column 'enc2': cannot read 'oops'"):
        read_table(path)


def test_ragged_row_is_an_error(tmp_path: Path) -> None:
    path = tmp_path / "r.csv"
    path.write_text("t,a\n0,1\n1\n")
    with pytest.raises(DataError, match=r"row 2: 1 cells; expected 2"):
        read_table(path)


def test_empty_and_duplicate_headers(tmp_path: Path) -> None:
    (tmp_path / "e.csv").write_text("")
    with pytest.raises(DataError, match="empty file"):
        read_table(tmp_path / "e.csv")
    (tmp_path / "d.csv").write_text("t,a,a\n1,2,3\n")
    with pytest.raises(DataError, match=r"duplicated column name\(s\) \['a'\]"):
        read_table(tmp_path / "d.csv")


def test_unknown_suffix_and_missing_file(tmp_path: Path) -> None:
    with pytest.raises(DataError, match=r"unknown table format '\.txt'"):
        read_table(tmp_path / "a.txt")
    with pytest.raises(DataError, match="no such file"):
        read_table(tmp_path / "missing.csv")


def test_npz_with_2d_column_is_rejected(tmp_path: Path) -> None:
    np.savez(tmp_path / "m.npz", t=np.zeros(3), a=np.zeros((3, 2)))
    with pytest.raises(DataError, match=r"column 'a' has shape \(3, 2\)"):
        read_table(tmp_path / "m.npz")


def test_unequal_columns_are_not_written(tmp_path: Path) -> None:
    with pytest.raises(DataError, match="columns differ in length"):
        write_table_atomic(tmp_path / "u.csv", {"a": np.zeros(3), "b": np.zeros(2)})
    assert list(tmp_path.iterdir()) == []


def test_failed_write_keeps_previous_file_and_leaves_no_temp(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = tmp_path / "out.csv"
    write_table_atomic(path, {"a": np.arange(3.0)})
    before = path.read_bytes()

    def broken_savetxt(*args: object, **kwargs: object) -> None:
        raise OSError("disk full")

    monkeypatch.setattr(np, "savetxt", broken_savetxt)
    with pytest.raises(OSError, match="disk full"):
        write_table_atomic(path, {"a": np.arange(10.0)})
    assert path.read_bytes() == before
    assert sorted(os.listdir(tmp_path)) == ["out.csv", "out.csv.json"]
