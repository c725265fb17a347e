"""Recordings from the DAQ formats (TDMS, MDF4, HDF5, Parquet) through a channel map, under the
CSV reader's rules: the same columns to the bit, stated units converted, and every bad input a
clear error naming the channel."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from hexapod.config import load_config
from hexapod.errors import ConfigError, DataError
from hexapod.io import (
    RECORDING_SUFFIXES,
    Recording,
    parse_channel_map,
    read_metadata,
    read_recording,
    read_results,
    write_recording,
    write_results,
)
from hexapod.io.formats import READERS
from tests.daq_files import SUFFIX, write_daq

FORMATS = tuple(SUFFIX)
N = 64


@pytest.fixture(scope="module")
def columns() -> dict[str, np.ndarray]:
    """A small six-strut recording with temperatures and a reference (seeded)."""
    rng = np.random.default_rng(21)
    q = rng.normal(size=(N, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    table = {"t": np.arange(N) * 1e-3}
    table.update({f"enc{i}": 0.7 + rng.normal(0, 1e-4, N) for i in range(1, 7)})
    table.update({f"acc{i}": rng.normal(0, 1, N) for i in range(1, 7)})
    table.update({f"temp{i}": 22 + rng.normal(0, 0.1, N) for i in range(1, 7)})
    table.update({f"ref_{a}": rng.normal(0, 0.01, N) for a in ("x", "y", "z")})
    table.update({f"ref_{a}": q[:, j] for j, a in enumerate(("qx", "qy", "qz", "qw"))})
    return table


def _same(a: Recording, b: Recording) -> None:
    for name in ("t", "encoders", "accels", "temperatures", "reference"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)


@pytest.mark.parametrize("fmt", FORMATS)
def test_each_format_reads_back_the_csv_recording_to_the_bit(fmt: str, columns, tmp_path: Path
                                                             ) -> None:
    write_recording(tmp_path / "rec.csv", Recording(
        t=columns["t"], encoders=np.column_stack([columns[f"enc{i}"] for i in range(1, 7)]),
        accels=np.column_stack([columns[f"acc{i}"] for i in range(1, 7)]),
        temperatures=np.column_stack([columns[f"temp{i}"] for i in range(1, 7)]),
        reference=np.column_stack([columns[f"ref_{a}"] for a in
                                   ("x", "y", "z", "qx", "qy", "qz", "qw")])))
    csv = read_recording(tmp_path / "rec.csv")
    path = tmp_path / f"rec{SUFFIX[fmt]}"
    channels = write_daq(path, columns, fmt)
    _same(read_recording(path, channels=channels), csv)


def test_a_recording_written_as_parquet_reads_back_without_a_map(columns, tmp_path: Path) -> None:
    rec = read_recording(_csv(tmp_path, columns))
    write_recording(tmp_path / "rec.parquet", rec, command="test")
    back = read_recording(tmp_path / "rec.parquet")
    _same(back, rec)
    assert back.stated_units["enc1"] == "m" and back.stated_units["acc1"] == "m/s2"
    assert read_metadata(tmp_path / "rec.parquet")["command"] == "test"


def _csv(tmp_path: Path, columns) -> Path:
    from hexapod.io import write_table_atomic

    return write_table_atomic(tmp_path / "plain.csv", columns)


@pytest.mark.parametrize("fmt", ["tdms", "mdf"])
def test_t_comes_from_the_formats_own_time_base(fmt: str, columns, tmp_path: Path) -> None:
    path = tmp_path / f"rec{SUFFIX[fmt]}"
    channels = write_daq(path, columns, fmt, time_channel=False)
    rec = read_recording(path, channels=channels)
    np.testing.assert_allclose(rec.t, columns["t"], rtol=0, atol=1e-15)
    assert rec.stated_units["t"] == "s"


@pytest.mark.parametrize("fmt", FORMATS)
def test_stated_units_are_converted_to_si(fmt: str, columns, tmp_path: Path) -> None:
    scaled = dict(columns)
    scaled["t"] = columns["t"] * 1e3
    scaled.update({f"enc{i}": columns[f"enc{i}"] * 1e3 for i in range(1, 7)})
    scaled.update({f"acc{i}": columns[f"acc{i}"] / 9.80665 for i in range(1, 7)})
    scaled.update({f"temp{i}": columns[f"temp{i}"] + 273.15 for i in range(1, 7)})
    units = {"t": "ms", **{f"enc{i}": "mm" for i in range(1, 7)},
             **{f"acc{i}": "g" for i in range(1, 7)}, **{f"temp{i}": "K" for i in range(1, 7)}}
    path = tmp_path / f"rec{SUFFIX[fmt]}"
    rec = read_recording(path, channels=write_daq(path, scaled, fmt, units=units))
    np.testing.assert_allclose(rec.t, columns["t"], rtol=1e-12, atol=1e-18)
    np.testing.assert_allclose(rec.encoders[:, 2], columns["enc3"], rtol=1e-12)
    np.testing.assert_allclose(rec.accels[:, 4], columns["acc5"], rtol=1e-12)
    np.testing.assert_allclose(rec.temperatures[:, 0], columns["temp1"], rtol=1e-12)
    # The estimator reading g: a channel stated in g is left as it is, one in m/s² divided.
    as_g = read_recording(path, channels=write_daq(path, scaled, fmt, units=units),
                          accel_units="g")
    np.testing.assert_array_equal(as_g.accels[:, 4], scaled["acc5"])


# --- bad inputs: each a one-line DataError naming the channel ------------------------------------


def _write(tmp_path: Path, columns, fmt: str, **changes):  # type: ignore[no-untyped-def]
    path = tmp_path / f"bad{SUFFIX[fmt]}"
    units = changes.pop("units", None)
    table = {**columns, **changes}
    return path, write_daq(path, {k: v for k, v in table.items() if v is not None}, fmt, units=units)


@pytest.mark.parametrize("fmt", FORMATS)
def test_a_missing_channel_is_named(fmt: str, columns, tmp_path: Path) -> None:
    path, channels = _write(tmp_path, columns, fmt, acc4=None)
    channels["acc4"] = channels["acc3"].replace("3", "4")
    with pytest.raises(DataError, match=r"channel 'Strut4.Accel' \(mapped to acc4\) not found; "
                                        r"the file has \["):
        read_recording(path, channels=channels)
    del channels["acc4"]
    with pytest.raises(DataError, match=r"column\(s\) \['acc4'\] have no channel.*--channels"):
        read_recording(path, channels=channels)


@pytest.mark.parametrize("fmt", FORMATS)
def test_a_unit_of_the_wrong_kind_is_named(fmt: str, columns, tmp_path: Path) -> None:
    path, channels = _write(tmp_path, columns, fmt, units={"enc2": "V"})
    with pytest.raises(DataError, match=r"column 'enc2' \(channel 'Strut2.Position'\): unit 'V' is "
                                        r"a voltage unit; expected a length unit, one of"):
        read_recording(path, channels=channels)


@pytest.mark.parametrize("fmt", FORMATS)
def test_an_unknown_unit_is_named(fmt: str, columns, tmp_path: Path) -> None:
    path, channels = _write(tmp_path, columns, fmt, units={"t": "fortnight"})
    with pytest.raises(DataError, match=r"column 't' \(channel 'Time.t'\): unit 'fortnight' is not "
                                        r"one this reader knows; expected a time unit"):
        read_recording(path, channels=channels)


@pytest.mark.parametrize("fmt", FORMATS)
def test_volts_where_the_estimator_reads_m_s2_names_accel_units(fmt: str, columns, tmp_path: Path
                                                                ) -> None:
    path, channels = _write(tmp_path, columns, fmt, units={"acc6": "mV"})
    with pytest.raises(DataError, match=r"'acc6' \(channel 'Strut6.Accel'\): unit 'mV', but the "
                                        r"estimator reads the accelerometers in m/s2: use "
                                        r"--accel-units V"):
        read_recording(path, channels=channels)


@pytest.mark.parametrize("fmt", FORMATS)
def test_a_nan_sample_is_named_by_row_and_channel(fmt: str, columns, tmp_path: Path) -> None:
    enc5 = columns["enc5"].copy()
    enc5[9] = np.nan
    path, channels = _write(tmp_path, columns, fmt, enc5=enc5)
    with pytest.raises(DataError, match=r"row 10, column 'enc5' \(channel 'Strut5.Position'\): nan "
                                        r"sample; expected a finite number"):
        read_recording(path, channels=channels)


@pytest.mark.parametrize("fmt", ["tdms", "hdf5"])
def test_a_channel_of_another_length_is_named(fmt: str, columns, tmp_path: Path) -> None:
    # (MDF4 channels of one group and Parquet columns cannot differ in length.)
    path, channels = _write(tmp_path, columns, fmt, acc2=columns["acc2"][:-3])
    with pytest.raises(DataError, match=rf"channel 'Strut2/Accel' \(acc2\) has {N - 3} samples; "
                                        rf"expected {N}, as t \('Time/t'\)"):
        read_recording(path, channels=channels)


def test_an_mdf_channel_of_another_group_length_is_named(columns, tmp_path: Path) -> None:
    from asammdf import MDF, Signal

    path = tmp_path / "two.mf4"
    mdf = MDF(version="4.10")
    mdf.append([Signal(columns[c], columns["t"], name=c, unit="m" if c.startswith("enc") else "")
                for c in columns if c != "t" and c != "acc1"])
    mdf.append([Signal(columns["acc1"][::2], columns["t"][::2], name="acc1")])
    mdf.save(path, overwrite=True)
    mdf.close()
    with pytest.raises(DataError, match=rf"channel 'acc1' \(acc1\) has {N // 2} samples; expected "
                                        rf"{N}, as t \('time base of enc1'\)"):
        read_recording(path)


@pytest.mark.parametrize(("module", "fmt", "extra"), [
    ("nptdms", "tdms", "tdms"), ("asammdf", "mdf", "mdf"), ("h5py", "hdf5", "hdf5"),
    ("pyarrow.parquet", "parquet", "parquet")])
def test_a_missing_library_names_its_extra(module: str, fmt: str, extra: str, columns,
                                           tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    path, channels = _write(tmp_path, columns, fmt)
    # None in sys.modules makes ``import module`` raise ImportError, as if not installed.
    monkeypatch.setitem(sys.modules, module, None)
    with pytest.raises(ConfigError, match=rf"pip install hexapod-pose\[{extra}\]$") as raised:
        read_recording(path, channels=channels)
    assert "\n" not in str(raised.value)


def test_a_file_that_is_not_its_format_is_named(tmp_path: Path) -> None:
    for suffix in (".tdms", ".mf4", ".h5", ".parquet"):
        path = tmp_path / f"text{suffix}"
        path.write_text("t,enc1\n0,1\n")
        with pytest.raises(DataError, match=rf"text{suffix}: cannot read as "):
            read_recording(path)
    with pytest.raises(DataError, match=r"unknown recording format '\.xlsx'"):
        read_recording(tmp_path / "rec.xlsx")


def test_every_suffix_has_a_reader_and_the_cli_and_fleet_know_them() -> None:
    from hexapod.cli import _files
    from hexapod.fleet import RECORDING_SUFFIXES as FLEET_SUFFIXES

    assert set(READERS) == set(RECORDING_SUFFIXES) == set(_files.RECORDING_SUFFIXES)
    assert set(FLEET_SUFFIXES) == set(RECORDING_SUFFIXES)


# --- the channel map: command line and model file -----------------------------------------------


def test_the_channel_map_parses_and_checks_its_keys() -> None:
    assert parse_channel_map("enc1=Strut1/Position, acc1 = Strut1/Accel,") == {
        "enc1": "Strut1/Position", "acc1": "Strut1/Accel"}
    with pytest.raises(ConfigError, match=r"enc7: not a recording column; expected some of t, "
                                          r"enc1..enc6"):
        parse_channel_map("enc7=Strut7/Position")
    with pytest.raises(ConfigError, match=r"'enc1/Strut1'; expected COLUMN=CHANNEL pairs"):
        parse_channel_map("enc1/Strut1")
    with pytest.raises(ConfigError, match=r"acc1: channel 'X' is also enc1"):
        parse_channel_map("enc1=X,acc1=X")


def test_the_model_files_channels_table_is_read_and_checked(tmp_path: Path) -> None:
    good = tmp_path / "machine.toml"
    good.write_text('[channels]\nenc1 = "Strut1/Position"\nt = "Time/t"\n')
    assert dict(load_config(good).channels) == {"enc1": "Strut1/Position", "t": "Time/t"}
    assert dict(load_config().channels) == {}
    bad = tmp_path / "bad.toml"
    bad.write_text('[channels]\nposition1 = "Strut1/Position"\n')
    with pytest.raises(ConfigError, match=r"channels\.position1: not a recording column"):
        load_config(bad)
    bad.write_text('[channels]\nenc1 = 3\n')
    with pytest.raises(ConfigError, match=r"channels\.enc1: 3; expected a channel name"):
        load_config(bad)


# --- results as Parquet ------------------------------------------------------------------------


def test_results_as_parquet_have_the_csv_columns_and_the_metadata_inside(tmp_path: Path) -> None:
    import pyarrow.parquet as pq

    rng = np.random.default_rng(5)
    n = 40
    poses = np.column_stack([rng.normal(size=(n, 3)), np.tile([0, 0, 0, 1.0], (n, 1))])
    a = rng.normal(size=(n, 6, 6)) * 1e-3
    cov = a @ np.swapaxes(a, 1, 2)
    args = (np.arange(n) * 1e-3, poses, None, rng.normal(0.7, 0.01, (n, 6)),
            rng.integers(0, 1 << 17, n))
    write_results(tmp_path / "p.csv", *args, covariances=cov, command="c", extra={"k": 1})
    write_results(tmp_path / "p.parquet", *args, covariances=cov, command="c", extra={"k": 1})
    csv, parquet = read_results(tmp_path / "p.csv"), read_results(tmp_path / "p.parquet")
    for name in ("t", "poses", "stds", "lengths", "flags", "covariances"):
        np.testing.assert_array_equal(getattr(parquet, name), getattr(csv, name), err_msg=name)
    assert read_metadata(tmp_path / "p.parquet") == read_metadata(tmp_path / "p.csv")
    schema = pq.read_schema(tmp_path / "p.parquet")
    assert schema.names == list(read_metadata(tmp_path / "p.csv")["columns"])
    assert schema.field("srx").metadata[b"unit"] == b"rad"
    assert not (tmp_path / "p.parquet.json").exists()


def test_a_csv_with_its_own_column_names_reads_through_the_map(columns, tmp_path: Path) -> None:
    from hexapod.io import write_table_atomic

    renamed = {f"Ch_{name}": values for name, values in columns.items()}
    path = write_table_atomic(tmp_path / "daq.csv", renamed)
    rec = read_recording(path, channels={name: f"Ch_{name}" for name in columns})
    _same(rec, read_recording(_csv(tmp_path, columns)))
    assert rec.stated_units == {}


def test_an_mdf_name_in_two_channel_groups_is_named(columns, tmp_path: Path) -> None:
    from asammdf import MDF, Signal

    path = tmp_path / "twice.mf4"
    mdf = MDF(version="4.10")
    mdf.append([Signal(columns[c], columns["t"], name=c) for c in columns if c != "t"])
    mdf.append([Signal(columns["enc1"], columns["t"], name="enc1")])
    mdf.save(path, overwrite=True)
    mdf.close()
    with pytest.raises(DataError, match=r"channel 'enc1' is in channel groups \[0, 1\]; expected "
                                        r"one channel of that name"):
        read_recording(path)


def test_writing_parquet_without_pyarrow_names_the_extra(tmp_path: Path,
                                                         monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "pyarrow.parquet", None)
    n = 3
    with pytest.raises(ConfigError, match=r"pip install hexapod-pose\[parquet\]$"):
        write_results(tmp_path / "p.parquet", np.arange(n) * 1e-3,
                      np.tile([0, 0, 0, 0, 0, 0, 1.0], (n, 1)), np.zeros((n, 6)),
                      np.full((n, 6), 0.7), np.zeros(n))
    assert not list(tmp_path.iterdir())
