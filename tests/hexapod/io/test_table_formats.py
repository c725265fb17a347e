"""Tables as users really bring them: BOM, quotes, delimiters, comments, bad bytes, odd archives."""

from __future__ import annotations

import csv
import io
from pathlib import Path

import numpy as np
import pytest

from hexapod.errors import DataError
from hexapod.io import read_table, write_table_atomic
from hexapod.io.metadata import NPZ_METADATA_KEY

EXPECTED = {"t": [0.0, 0.001], "enc1": [1.5, 1.25]}


@pytest.mark.parametrize("text", [
    "\ufefft,enc1\n0,1.5\n0.001,1.25\n",                   # Excel "CSV UTF-8" byte-order mark
    '"t","enc1"\n0,1.5\n0.001,1.25\n',                      # quoted header
    '\ufeff"t";"enc1"\n0;1.5\n0.001;1.25\n',                # BOM + quotes + semicolons
    "t;enc1\n0;1.5\n0.001;1.25\n",                          # semicolon-delimited
    "t\tenc1\n0\t1.5\n0.001\t1.25\n",                       # tab-delimited
    "# hexapod simulate, an older version\nt,enc1\n0,1.5\n0.001,1.25\n",  # leading comment
    "t,enc1\r\n0,1.5\r\n0.001,1.25\r\n",                    # Windows line ends
    " t , enc1 \n0, 1.5\n0.001, 1.25\n",                    # spaces around names and cells
    '"t","enc1"\n"0","1.5"\n"0.001","1.25"\n',              # quoted numbers too
    "\n\nt,enc1\n0,1.5\n\n0.001,1.25\n\n",                  # blank lines
], ids=["bom", "quoted", "bom-quoted-semicolon", "semicolon", "tab", "comment", "crlf", "spaces",
        "quoted-cells", "blank-lines"])
def test_awkward_but_valid_csv_reads_the_same(tmp_path: Path, text: str) -> None:
    path = tmp_path / "r.csv"
    path.write_bytes(text.encode("utf-8"))
    table = read_table(path)
    assert list(table) == list(EXPECTED)
    for name, values in EXPECTED.items():
        np.testing.assert_array_equal(table[name], values)


@pytest.mark.parametrize("content, match", [
    (b"t;enc1\n0;1,5\n", r"row 1, column 'enc1': cannot read '1,5' as a number \(a decimal comma\?"),
    (b"t,enc1\n0;1.5\n", r"row 1: 1 cells; expected 2 .*contains semicolons but the header is "
                         r"comma-delimited"),
    (b"0,1.5\n0.001,1.25\n", r"line 1 '0,1.5' is numbers; expected a header row of column names"),
    (b"t,enc1\n0,1.5\n\xff\xfe,2\n", r"byte \d+ .* is not UTF-8 text; expected a UTF-8"),
    (b"# only a comment\n\n", r"empty file; expected a header row"),
    (b"t,,enc1\n0,1,2\n", r"header has an empty column name"),
    (b"t,enc1\n0,1.5,7\n", r"row 1: 3 cells; expected 2"),
    (b"t,enc1\n0,abc\n", r"row 1, column 'enc1': cannot read 'abc' as a number$"),
], ids=["decimal-comma", "mixed-delimiters", "no-header", "latin1", "comment-only", "empty-name",
        "extra-cell", "word"])
def test_bad_csv_is_one_clear_error(tmp_path: Path, content: bytes, match: str) -> None:
    path = tmp_path / "bad.csv"
    path.write_bytes(content)
    with pytest.raises(DataError, match=match):
        read_table(path)


def test_a_folder_or_a_non_path_is_a_data_error(tmp_path: Path) -> None:
    (tmp_path / "d.csv").mkdir()
    with pytest.raises(DataError, match=r"d\.csv: is a folder; expected a \.csv file"):
        read_table(tmp_path / "d.csv")
    with pytest.raises(DataError, match=r"path: \{'t': 1\} \(dict\); expected a file path"):
        read_table({"t": 1})  # type: ignore[arg-type]


@pytest.mark.parametrize("make, match", [
    (lambda p: np.savez(p, t=np.zeros(2), name=np.array([{"a": 1}, 2], dtype=object)),
     r"column 'name' cannot be read without pickle"),
    (lambda p: np.savez(p, t=np.zeros(2), label=np.array(["a", "b"])),
     r"column 'label' has dtype <U1; expected numbers"),
    (lambda p: p.write_bytes(b"not a zip archive"), r"cannot read as \.npz"),
    (lambda p: np.save(open(p, "wb"), np.zeros(3)), r"a single \.npy array, not an \.npz archive"),
    (lambda p: np.savez(p, t=np.zeros(3), a=np.zeros(2)), r"columns differ in length"),
], ids=["object-array", "string-array", "not-zip", "npy-renamed", "ragged"])
def test_bad_npz_is_one_clear_error(tmp_path: Path, make, match: str) -> None:  # type: ignore[no-untyped-def]
    path = tmp_path / "bad.npz"
    make(path)
    with pytest.raises(DataError, match=match):
        read_table(path)


def test_written_csv_opens_with_standard_readers(tmp_path: Path) -> None:
    columns = {"t": np.arange(3) * 1e-3, "enc1": np.array([1.0, 1.5, 2.0])}
    path = write_table_atomic(tmp_path / "w.csv", columns)
    text = path.read_text()
    assert text.startswith("t,enc1\n")
    rows = list(csv.DictReader(io.StringIO(text)))
    assert [float(r["enc1"]) for r in rows] == [1.0, 1.5, 2.0]
    array = np.genfromtxt(path, names=True, delimiter=",")
    assert array.dtype.names == ("t", "enc1")
    np.testing.assert_array_equal(np.loadtxt(path, delimiter=",", skiprows=1)[:, 1], columns["enc1"])


def test_npz_metadata_entry_is_not_a_column(tmp_path: Path) -> None:
    path = write_table_atomic(tmp_path / "w.npz", {"t": np.arange(3.0)})
    with np.load(path) as archive:
        assert NPZ_METADATA_KEY in archive.files
    assert list(read_table(path)) == ["t"]


@pytest.mark.parametrize("name", ["a,b", "a;b", 'a"b', "", NPZ_METADATA_KEY])
def test_unwritable_column_names_are_refused(tmp_path: Path, name: str) -> None:
    with pytest.raises(DataError, match="empty, reserved or contains a delimiter or quote"):
        write_table_atomic(tmp_path / "n.csv", {name: np.zeros(2)})
    assert list(tmp_path.iterdir()) == []
