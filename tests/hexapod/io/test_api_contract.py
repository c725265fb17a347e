"""Every public entry point of hexapod.io answers bad arguments with the project's own errors."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from hexapod.errors import DataError, HexapodError
from hexapod.io import (
    Recording,
    check_time,
    make_metadata,
    read_recording,
    read_results,
    read_table,
    recording_from_columns,
    write_recording,
    write_results,
    write_table_atomic,
)

N = 4
GOOD = {"t": np.arange(N) * 1e-3, **{f"enc{i}": np.ones(N) for i in range(1, 7)},
        **{f"acc{i}": np.zeros(N) for i in range(1, 7)}}

CASES: dict[str, tuple[Callable[[Path], object], str]] = {
    "read_table-int": (lambda p: read_table(5), r"path: 5 \(int\); expected a file path"),  # type: ignore[arg-type]
    "read_recording-none": (lambda p: read_recording(None), r"path: None"),  # type: ignore[arg-type]
    "read_results-folder": (lambda p: read_results(p), r"unknown table format .\(no suffix\).; expected one"),
    "read_results-recording": (lambda p: read_results(write_table_atomic(p / "r.csv", GOOD)),
                               r"r\.csv: result column\(s\) \['x', 'y'"),
    "columns-list": (lambda p: recording_from_columns([1, 2]), r"table is a list; expected a mapping"),  # type: ignore[arg-type]
    "columns-strings": (lambda p: recording_from_columns({**GOOD, "enc3": ["a"] * N}),
                        r"column 'enc3' is not numeric"),
    "check_time-text": (lambda p: check_time("abc"), r"column 't' is not numeric"),  # type: ignore[arg-type]
    "check_time-2d": (lambda p: check_time(np.zeros((3, 2))), r"t has shape \(3, 2\); expected \(N,\)"),
    "recording-ragged": (lambda p: Recording(t=np.arange(3.0), encoders=np.ones((2, 6)),
                                             accels=np.ones((3, 6))), r"encoders has shape \(2, 6\)"),
    "recording-text": (lambda p: Recording(t=np.arange(3.0), encoders="x", accels=np.ones((3, 6))),  # type: ignore[arg-type]
                       r"column 'encoders' is not numeric"),
    "write_recording-dict": (lambda p: write_recording(p / "r.csv", GOOD),  # type: ignore[arg-type]
                             r"recording: a dict; expected a hexapod\.io\.Recording"),
    "write_results-shape": (lambda p: write_results(p / "r.csv", np.arange(3.0), np.zeros((3, 6)),
                                                    np.zeros((3, 6)), np.zeros((3, 6)), np.zeros(3)),
                            r"poses has shape \(3, 6\); expected \(3, 7\)"),
    "write_results-t": (lambda p: write_results(p / "r.csv", "abc", None, None, None, None,  # type: ignore[arg-type]
                                                covariances=np.zeros((1, 6, 6))),
                        r"results: t is a str"),
    "write_table-list": (lambda p: write_table_atomic(p / "r.csv", [1, 2]),  # type: ignore[arg-type]
                         r"columns is a list; expected a mapping"),
    "write_table-suffix": (lambda p: write_table_atomic(p / "r.xlsx", GOOD),
                           r"unknown table format '\.xlsx'"),
    "write_table-missing-folder": (lambda p: write_table_atomic(p / "no" / "r.csv", GOOD),
                                   r"folder .*no does not exist"),
    "metadata-columns": (lambda p: make_metadata("x", {"t": "s"}),  # type: ignore[dict-item]
                         r"columns: .*expected a mapping name -> \(unit, description\)"),
    "metadata-extra": (lambda p: make_metadata("x", {}, extra=[1]),  # type: ignore[arg-type]
                       r"extra: a list; expected a mapping"),
}


@pytest.mark.parametrize("call, match", CASES.values(), ids=CASES.keys())
def test_bad_arguments_raise_project_errors(tmp_path: Path, call: Callable[[Path], object],
                                            match: str) -> None:
    with pytest.raises(HexapodError, match=match) as info:
        call(tmp_path)
    assert isinstance(info.value, (DataError, OSError))
