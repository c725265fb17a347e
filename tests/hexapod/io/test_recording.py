"""Tests of reading, checking and writing six-strut recordings."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from hexapod.errors import DataError
from hexapod.io import (
    REFERENCE_COLUMNS,
    Recording,
    read_recording,
    read_table,
    write_recording,
    write_table_atomic,
)


def _recording(n: int = 50, *, seed: int = 0, reference: bool = True) -> Recording:
    rng = np.random.default_rng(seed)
    t = np.arange(n) * 1e-3
    poses = None
    if reference:
        quats = rng.normal(size=(n, 4))
        quats /= np.linalg.norm(quats, axis=1, keepdims=True)
        poses = np.column_stack([rng.normal(size=(n, 3)), quats])
    return Recording(
        t=t,
        encoders=1.0 + 0.01 * rng.normal(size=(n, 6)),
        accels=rng.normal(size=(n, 6)),
        temperatures=22.0 + rng.normal(size=(n, 6)),
        reference=poses,
        source="test",
    )


@pytest.mark.parametrize("suffix", [".csv", ".npz"])
def test_round_trip(tmp_path: Path, suffix: str) -> None:
    rec = _recording()
    back = read_recording(write_recording(tmp_path / f"r{suffix}", rec))
    for name in ("t", "encoders", "accels", "temperatures", "reference"):
        np.testing.assert_array_equal(getattr(back, name), getattr(rec, name))
    assert back.source == f"r{suffix}"


def test_optional_groups_absent(tmp_path: Path) -> None:
    rec = Recording(t=np.arange(4.0), encoders=np.ones((4, 6)), accels=np.zeros((4, 6)))
    back = read_recording(write_recording(tmp_path / "m.csv", rec))
    assert back.temperatures is None and back.reference is None


def test_recording_is_immutable() -> None:
    rec = _recording(5)
    with pytest.raises(ValueError, match="read-only"):
        rec.encoders[0, 0] = 2.0


def _write_modified(tmp_path: Path, change) -> Path:  # type: ignore[no-untyped-def]
    columns = dict(_recording().to_columns())
    columns = {name: np.array(value) for name, value in columns.items()}
    change(columns)
    return write_table_atomic(tmp_path / "bad.csv", columns)


def test_missing_column(tmp_path: Path) -> None:
    path = _write_modified(tmp_path, lambda c: c.pop("acc4"))
    with pytest.raises(DataError, match=r"bad\.csv: column\(s\) \['acc4'\] missing"):
        read_recording(path)


def test_partial_optional_group(tmp_path: Path) -> None:
    path = _write_modified(tmp_path, lambda c: c.pop("temp2"))
    with pytest.raises(DataError, match=r"\['temp2'\] missing; temp1\.\.temp6 come all or none"):
        read_recording(path)


def test_nan_names_row_and_column(tmp_path: Path) -> None:
    def put_nan(columns: dict[str, np.ndarray]) -> None:
        columns["enc3"][11] = np.nan

    with pytest.raises(DataError, match=r"bad\.csv: row 12, column 'enc3': nan sample"):
        read_recording(_write_modified(tmp_path, put_nan))


def test_duplicated_row(tmp_path: Path) -> None:
    def duplicate(columns: dict[str, np.ndarray]) -> None:
        for name, value in columns.items():
            columns[name] = np.insert(value, 20, value[19])

    with pytest.raises(DataError, match=r"row 21, column 't': .*\(duplicated row\)"):
        read_recording(_write_modified(tmp_path, duplicate))


def test_time_going_backwards(tmp_path: Path) -> None:
    def swap(columns: dict[str, np.ndarray]) -> None:
        columns["t"][[30, 31]] = columns["t"][[31, 30]]

    with pytest.raises(DataError, match=r"row 32, column 't': .*time goes backwards"):
        read_recording(_write_modified(tmp_path, swap))


def test_dropped_row_is_accepted_and_reported(tmp_path: Path) -> None:
    def drop(columns: dict[str, np.ndarray]) -> None:
        for name, value in columns.items():
            columns[name] = np.delete(value, 25)

    rec = read_recording(_write_modified(tmp_path, drop))
    assert len(rec) == 49
    assert len(rec.notes) == 1
    assert "1 gap(s) in column 't' accepted, the longest 2 ms (2 median steps) before row 26" in rec.notes[0]


def test_gap_over_the_limit_is_read_and_named_by_its_row(tmp_path: Path) -> None:
    def drop(columns: dict[str, np.ndarray]) -> None:
        for name, value in columns.items():
            columns[name] = np.delete(value, range(20, 32))

    # 13 periods, over max_gap_factor (10): read (the estimator restarts its filters there).
    rec = read_recording(_write_modified(tmp_path, drop))
    assert len(rec) == 38
    assert rec.notes == (
        "bad.csv: 1 gap(s) in column 't' accepted, the longest 13 ms (13 median steps) before row 21",
        "bad.csv: the filters restart after 1 gap(s) of over max_gap_factor periods in column 't', "
        "the first before row 21 (flagged RESTART)",
    )


def test_bad_reference_quaternion(tmp_path: Path) -> None:
    def scale(columns: dict[str, np.ndarray]) -> None:
        columns["ref_qw"][7] *= 2.0

    with pytest.raises(DataError, match=r"row 8, columns 'ref_qx\.\.ref_qw': quaternion norm"):
        read_recording(_write_modified(tmp_path, scale))


def test_shape_checks_in_constructor() -> None:
    with pytest.raises(DataError, match=r"encoders has shape \(3, 5\); expected \(3, 6\)"):
        Recording(t=np.arange(3.0), encoders=np.ones((3, 5)), accels=np.ones((3, 6)))


def test_slice_and_columns() -> None:
    rec = _recording(20)
    part = rec.slice(5, 10)
    assert len(part) == 5
    np.testing.assert_array_equal(part.reference, rec.reference[5:10])
    assert set(REFERENCE_COLUMNS) <= set(rec.to_columns())
    assert rec.dt == pytest.approx(1e-3)


def test_written_csv_has_contract_header(tmp_path: Path) -> None:
    path = write_recording(tmp_path / "h.csv", _recording(3))
    assert list(read_table(path))[:13] == ["t"] + [f"enc{i}" for i in range(1, 7)] + [
        f"acc{i}" for i in range(1, 7)
    ]


def test_columns_not_part_of_a_recording_are_named_in_its_notes() -> None:
    from hexapod.io.recording import recording_from_columns

    n = 20
    table = {"t": np.arange(n) * 1e-3, **{f"enc{i}": np.full(n, 1.1) for i in range(1, 7)},
             **{f"acc{i}": np.full(n, 9.1) for i in range(1, 7)},
             **{f"tmp{i}": np.full(n, 22.0) for i in range(1, 7)}, "enc7": np.full(n, 1.1)}
    rec = recording_from_columns(table, "r.csv")
    assert rec.temperatures is None
    assert any("tmp1, tmp2" in note and "enc7" in note and "ignored" in note for note in rec.notes)
