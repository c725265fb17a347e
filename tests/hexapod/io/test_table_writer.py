"""The block-by-block CSV writer: the whole-table writer's bytes, all or nothing."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from estimation.errors import DataError
from hexapod.io import write_table_atomic
from hexapod.io.metadata import make_metadata, sidecar_path
from hexapod.io.table_writer import CsvTableWriter


def _columns(n: int) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(0)
    return {"t": np.arange(n) * 1e-3, "x": rng.standard_normal(n) * 1e-7,
            "flags": rng.integers(0, 2**20, n).astype(float), "c": np.full(n, np.nan)}


def test_blocks_give_the_bytes_of_one_table(tmp_path: Path) -> None:
    cols = _columns(40_000)
    metadata = make_metadata("table", {name: ("", "") for name in cols})
    whole = write_table_atomic(tmp_path / "whole.csv", cols, metadata=metadata)
    with CsvTableWriter(tmp_path / "blocks.csv", list(cols), metadata) as writer:
        for start in range(0, 40_000, 17_000):
            writer.write({k: v[start:start + 17_000] for k, v in cols.items()})
    assert writer.rows == 40_000
    assert (tmp_path / "blocks.csv").read_bytes() == whole.read_bytes()
    assert sidecar_path(tmp_path / "blocks.csv").read_text() == sidecar_path(whole).read_text()


def test_a_failure_mid_table_leaves_no_file(tmp_path: Path) -> None:
    cols = _columns(100)
    target = tmp_path / "out.csv"
    with pytest.raises(RuntimeError), CsvTableWriter(target, list(cols), make_metadata(
            "table", {name: ("", "") for name in cols})) as writer:
        writer.write(cols)
        raise RuntimeError("the estimate failed half way")
    assert list(tmp_path.iterdir()) == []


def test_a_block_missing_a_column_is_refused(tmp_path: Path) -> None:
    cols = _columns(10)
    with pytest.raises(DataError, match=r"without column\(s\) \['c'\]"), CsvTableWriter(
            tmp_path / "out.csv", list(cols), make_metadata("table", {})) as writer:
        writer.write({k: v for k, v in cols.items() if k != "c"})
    with pytest.raises(DataError, match=r"is a \.csv"):
        CsvTableWriter(tmp_path / "out.npz", list(cols), make_metadata("table", {}))
