"""Bad inputs end in one line and exit 2; awkward but valid ones work; outputs open anywhere."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pandas
import pytest

from estimation.sensors.accelerometer import AccelerometerSpec, acceleration_to_volts
from hexapod.config import load_config
from hexapod.errors import ConfigError
from hexapod.io import (
    COVARIANCE_COLUMNS,
    RESULT_COLUMNS,
    PoseFlag,
    read_recording,
    read_results,
    read_table,
    write_table_atomic,
)


@pytest.fixture()
def columns(session_recording: Path) -> dict[str, np.ndarray]:
    """The session recording's columns, to spoil one way or another."""
    return dict(read_table(session_recording))


def _spoil(columns: dict[str, np.ndarray], how: str) -> dict[str, np.ndarray]:
    out = dict(columns)
    if how == "mm":
        out.update({f"enc{i}": columns[f"enc{i}"] * 1e3 for i in range(1, 7)})
    elif how == "um":
        out.update({f"enc{i}": columns[f"enc{i}"] * 1e6 for i in range(1, 7)})
    elif how == "ms":
        out["t"] = columns["t"] * 1e3
    elif how == "us":
        out["t"] = columns["t"] * 1e6
    elif how == "g":
        out.update({f"acc{i}": columns[f"acc{i}"] / 9.80665 for i in range(1, 7)})
    elif how == "flipped3":
        out["acc3"] = -columns["acc3"]
    elif how == "volts":
        spec = AccelerometerSpec.kistler_8304b2()
        out.update({f"acc{i}": acceleration_to_volts(columns[f"acc{i}"], spec) for i in range(1, 7)})
    elif how == "gap":
        keep = np.ones(len(columns["t"]), dtype=bool)
        keep[300:320] = False
        out = {name: value[keep] for name, value in columns.items()}
    elif how == "duplicate":
        out = {name: np.insert(value, 100, value[99]) for name, value in columns.items()}
    elif how == "nan":
        out["enc2"] = columns["enc2"].copy()
        out["enc2"][41] = np.nan
    elif how == "no-acc4":
        del out["acc4"]
    return out


SPOILED = {
    "encoders-in-mm": ("mm", "column 'enc1': median 107", "--length-units mm"),
    "encoders-in-um": ("um", "it looks like um", "--length-units um"),
    "time-in-ms": ("ms", "column 't': median step 1 s (1 Hz)", "--time-units ms"),
    "time-in-us": ("us", "the time looks like us", "--time-units us"),
    "accel-in-g": ("g", "column 'acc1': rest level 0.93", "--accel-units g"),
    "accel-in-volts": ("volts", "column 'acc1': rest level 3.4", "--accel-units V"),
    "accel-flipped": ("flipped3", "column 'acc3': rest level -9.", "a flipped sensor axis"),
    "duplicated-row": ("duplicate", "row 101, column 't'", "duplicated row"),
    "nan-encoder": ("nan", "row 42, column 'enc2': nan sample", "expected a finite number"),
    "missing-column": ("no-acc4", "column(s) ['acc4'] missing", "a recording needs t"),
}


@pytest.mark.parametrize("how, first, second", SPOILED.values(), ids=SPOILED.keys())
def test_spoiled_recordings_are_named_not_estimated(tmp_path: Path, columns: dict[str, np.ndarray],
                                                   how: str, first: str, second: str,
                                                   cli, snapshot) -> None:  # type: ignore[no-untyped-def]
    path = write_table_atomic(tmp_path / "bad.csv", _spoil(columns, how))
    before = snapshot(tmp_path)
    outcome = cli(["estimate", path, "--out", tmp_path / "p.csv"])
    assert outcome.status == 2
    line = outcome.first_error_line
    assert line.startswith("hexapod estimate: error: bad.csv: ")
    assert first in line and second in line
    assert len(outcome.err.splitlines()) == 1 and "Traceback" not in outcome.err
    assert snapshot(tmp_path) == before


def test_a_gap_of_twenty_rows_is_estimated_and_the_filters_restart_there(
        tmp_path: Path, columns: dict[str, np.ndarray], cli) -> None:  # type: ignore[no-untyped-def]
    # 21 periods, over max_gap_factor (10): once refused by the reader, which the estimator
    # restarts across; now read, noted, and the row after it flagged RESTART.
    path = write_table_atomic(tmp_path / "gap.csv", _spoil(columns, "gap"))
    out = tmp_path / "p.csv"
    outcome = cli(["estimate", path, "--out", out])
    assert outcome.status == 0, outcome.err
    assert "the filters restart after 1 gap(s) of over max_gap_factor periods in column 't', " \
           "the first before row 301 (flagged RESTART)" in outcome.err
    flags = read_results(out).flags.astype(int)
    assert flags[300] & PoseFlag.RESTART and flags[300] & PoseFlag.TIME_IRREGULAR
    assert not np.any(flags[250:300] & PoseFlag.RESTART)


def test_units_converted_at_the_edge_give_the_same_poses(
        tmp_path: Path, columns: dict[str, np.ndarray], session_results: Path,
        cli) -> None:  # type: ignore[no-untyped-def]
    spoiled = _spoil(_spoil(columns, "mm"), "ms")
    path = write_table_atomic(tmp_path / "mm_ms.csv", spoiled)
    out = tmp_path / "p.csv"
    outcome = cli(["estimate", path, "--out", out, "--length-units", "mm", "--time-units", "ms"])
    assert outcome.status == 0, outcome.err
    got, want = read_results(out), read_results(session_results)
    np.testing.assert_allclose(got.t, want.t, rtol=0, atol=1e-12)
    np.testing.assert_allclose(got.poses, want.poses, rtol=0, atol=1e-9)  # 1 nm: rounding only
    np.testing.assert_allclose(got.covariances, want.covariances, rtol=1e-6, atol=1e-24)
    assert json.loads(out.with_name("p.csv.json").read_text())["command"].endswith(
        "--length-units mm --time-units ms")


def test_spreadsheet_export_reads_like_the_original(tmp_path: Path, session_recording: Path) -> None:
    text = session_recording.read_text()
    lines = text.splitlines()
    header = ";".join(f'"{name}"' for name in lines[0].split(","))
    body = [line.replace(",", ";") for line in lines[1:]]
    exported = tmp_path / "export.csv"
    exported.write_bytes(("\ufeff" + "\r\n".join([header, *body]) + "\r\n").encode("utf-8"))
    a, b = read_recording(session_recording), read_recording(exported)
    for name in ("t", "encoders", "accels", "temperatures", "reference"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))


CONFIGS = {
    "folder": (lambda p: p.mkdir(), "c.toml: is a folder; expected a TOML config file"),
    "not-utf8": (lambda p: p.write_bytes(b"[strut_bed]\nname = '\xe9'\n"), "is not UTF-8; expected a UTF-8"),
    "bad-toml": (lambda p: p.write_text("[strut_bed\n"), "c.toml: not valid TOML"),
    "missing": (lambda p: None, "c.toml: no such config file"),
    "unknown-key": (lambda p: p.write_text("[strut_bed]\nq_jerkk = 1.0\n"), "q_jerkk"),
}


@pytest.mark.parametrize("command", ["estimate", "strut", "budget", "urdf"])
@pytest.mark.parametrize("make, fragment", CONFIGS.values(), ids=CONFIGS.keys())
def test_bad_config_files_are_one_line(tmp_path: Path, session_recording: Path, command: str,
                                       make, fragment: str, cli) -> None:  # type: ignore[no-untyped-def]
    config = tmp_path / "c.toml"
    make(config)
    strut = tmp_path / "s.csv"
    strut.write_text("t,encoder,accel\n0,0,0\n0.001,0,0\n")
    argv = {
        "estimate": ["estimate", session_recording, "--out", tmp_path / "p.csv"],
        "strut": ["strut", strut, "--out", tmp_path / "f.csv"],
        "budget": ["budget", "--out", tmp_path / "b"],
        "urdf": ["urdf", "--out", tmp_path / "h.urdf"],
    }[command]
    outcome = cli([*argv, "--config", config])
    assert outcome.status == 2
    assert outcome.first_error_line.startswith(f"hexapod {command}: error: ")
    assert fragment in outcome.first_error_line and len(outcome.err.splitlines()) == 1
    assert {p.name for p in tmp_path.iterdir()} <= {"c.toml", "s.csv"}


@pytest.mark.parametrize("value, match", [
    ({"filter": {}}, r"path: dict \{'filter': \{\}\}; expected a TOML file path"),
    (3, r"path: int 3; expected a TOML file path"),
])
def test_load_config_refuses_what_is_not_a_path(value: object, match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        load_config(value)  # type: ignore[arg-type]


BAD_RECORDING_FILES = {
    "missing": (lambda p: None, "rec.csv: no such file"),
    "folder": (lambda p: p.mkdir(), "rec.csv: is a folder; expected a .csv file"),
    "latin-1": (lambda p: p.write_bytes(b"t,enc1\n0,\xe9\n"), "is not UTF-8 text"),
    "empty": (lambda p: p.write_text(""), "rec.csv: empty file"),
    "no-header": (lambda p: p.write_text("0,1\n1,2\n"), "expected a header row of column names first"),
}


@pytest.mark.parametrize("make, fragment", BAD_RECORDING_FILES.values(), ids=BAD_RECORDING_FILES.keys())
def test_unreadable_recordings_are_one_line(tmp_path: Path, make, fragment: str,
                                            cli) -> None:  # type: ignore[no-untyped-def]
    make(tmp_path / "rec.csv")
    outcome = cli(["estimate", tmp_path / "rec.csv", "--out", tmp_path / "p.csv"])
    assert outcome.status == 2 and fragment in outcome.first_error_line
    assert not (tmp_path / "p.csv").exists()


def test_object_array_npz_is_one_line(tmp_path: Path, cli) -> None:  # type: ignore[no-untyped-def]
    np.savez(tmp_path / "rec.npz", t=np.zeros(3), enc1=np.array([None, 1, 2], dtype=object))
    outcome = cli(["estimate", tmp_path / "rec.npz", "--out", tmp_path / "p.csv"])
    assert outcome.status == 2
    assert "column 'enc1' cannot be read without pickle" in outcome.first_error_line


@pytest.mark.parametrize("argv, fragment", [
    (["simulate", "--seed", "-1"], "argument --seed: -1 out of range; expected 0 <= value < 2**32"),
    (["demo", "--seed", "2**40"], "argument --seed: '2**40' is not an integer"),
    (["simulate", "--feed-mm-s", "0"], "argument --feed-mm-s: 0.0; expected a finite number > 0"),
    (["simulate", "--radius-mm", "nan"], "argument --radius-mm: nan; expected a finite number > 0"),
    (["simulate", "--toolpath", "square"], "argument --toolpath: invalid choice: 'square'"),
    (["estimate", "r.csv", "--out", "p.csv", "--length-units", "inch"], "invalid choice: 'inch'"),
    (["frobnicate"], "invalid choice: 'frobnicate'"),
    (["estimate", "r.csv"], "the following arguments are required: --out"),
])
def test_bad_options_are_usage_errors(tmp_path: Path, argv: list[str], fragment: str,
                                      cli) -> None:  # type: ignore[no-untyped-def]
    outcome = cli([*argv, *(["--out", tmp_path / "r.csv"] if argv[0] == "simulate" else [])])
    assert outcome.status == 2
    assert outcome.err.startswith("usage: hexapod")
    assert fragment in outcome.err.splitlines()[-1]


def test_simulate_rejects_a_negative_dwell(tmp_path: Path, cli) -> None:  # type: ignore[no-untyped-def]
    outcome = cli(["simulate", "--dwell-s", "-1", "--out", tmp_path / "r.csv"])
    assert outcome.status == 2
    assert outcome.first_error_line == ("hexapod simulate: error: --dwell-s: -1.0; expected a finite "
                                        "number >= 0 [s]")


def _load_everywhere(path: Path, names: list[str]) -> None:
    """``path`` opens with the csv module, numpy and pandas, all reading the same last row."""
    with path.open(newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert list(rows[0]) == names
    last = np.array([float(rows[-1][n]) for n in names])
    assert np.all(np.isfinite(last)), dict(zip(names, last, strict=True))
    array = np.genfromtxt(path, names=True, delimiter=",")
    assert list(array.dtype.names) == names and array.shape == (len(rows),)
    np.testing.assert_array_equal([array[-1][n] for n in names], last)
    assert np.loadtxt(path, delimiter=",", skiprows=1).shape == (len(rows), len(names))
    frame = pandas.read_csv(path)
    assert list(frame.columns) == names and len(frame) == len(rows)
    np.testing.assert_array_equal(frame.iloc[-1].to_numpy(dtype=float), last)


def test_simulate_and_estimate_outputs_open_with_standard_readers(
        session_recording: Path, session_results: Path) -> None:
    _load_everywhere(session_recording, list(read_table(session_recording)))
    assert list(read_table(session_recording))[:13] == [
        "t", *[f"enc{i}" for i in range(1, 7)], *[f"acc{i}" for i in range(1, 7)]]
    _load_everywhere(session_results, [*RESULT_COLUMNS, *COVARIANCE_COLUMNS])
    meta = json.loads(session_results.with_name("poses.csv.json").read_text())
    assert meta["format"] == "hexapod-pose/results" and meta["command"].startswith("hexapod estimate")
    assert set(meta["columns"]) == {*RESULT_COLUMNS, *COVARIANCE_COLUMNS}


def test_strut_output_opens_with_standard_readers(tmp_path: Path, cli) -> None:  # type: ignore[no-untyped-def]
    from hexapod.twin import MoveSpec, StrutBedSpec, simulate_strut_bed

    bed = StrutBedSpec(move=MoveSpec(move_duration_s=0.3, rest_before_s=0.3, rest_between_s=0.1,
                                     rest_after_s=0.2))
    run = simulate_strut_bed(bed, seed=4)
    rec = write_table_atomic(tmp_path / "strut.csv", {"t": run.t, "encoder": run.encoder,
                                                      "accel": run.accel})
    outcome = cli(["strut", rec, "--out", tmp_path / "fused.csv"])
    assert outcome.status == 0, outcome.err
    names = ["t", "position", "velocity", "acceleration", "position_std", "velocity_std", "nis", "flags"]
    _load_everywhere(tmp_path / "fused.csv", names)
    meta = json.loads((tmp_path / "fused.csv.json").read_text())
    assert meta["columns"]["velocity"]["unit"] == "m/s" and meta["flags"]["2"] == "encoder gated"
    # and its time column in ms is caught, or converted
    ms = write_table_atomic(tmp_path / "ms.csv", {"t": run.t * 1e3, "encoder": run.encoder,
                                                  "accel": run.accel})
    outcome = cli(["strut", ms, "--out", tmp_path / "f2.csv"])
    assert outcome.status == 2 and "use --time-units ms" in outcome.first_error_line
    assert cli(["strut", ms, "--out", tmp_path / "f2.csv", "--time-units", "ms"]).status == 0
