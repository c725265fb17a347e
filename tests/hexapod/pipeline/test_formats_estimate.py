"""A twin recording through every format gives the CSV path's poses to the bit, and a long
run's result written as Parquet (row group by row group) holds the CSV result's numbers."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from hexapod.cli.main import main
from hexapod.errors import ConfigError
from hexapod.io import read_metadata, read_results, write_recording
from hexapod.io.recording import Recording
from hexapod.model import Hexapod
from hexapod.pipeline.service import EstimateRequest, Machine, estimate_file
from hexapod.twin.hexapod_twin import TwinRun
from kinematics.forward import ForwardSolver
from tests.daq_files import SUFFIX, write_daq

REQUEST = EstimateRequest(identify=False)


def _columns(rec: Recording) -> dict[str, np.ndarray]:
    return {name: np.asarray(values) for name, values in rec.to_columns().items()}


@pytest.fixture(scope="module")
def machine(hexapod: Hexapod, solver: ForwardSolver) -> Machine:
    return Machine.load(None, REQUEST, hexapod=hexapod, solver=solver)


@pytest.fixture(scope="module")
def baseline(short_run: TwinRun, machine: Machine, tmp_path_factory: pytest.TempPathFactory
             ) -> tuple[Path, Path]:
    """The twin run with its reference as CSV, and its estimate (the CSV path)."""
    folder = tmp_path_factory.mktemp("formats")
    write_recording(folder / "run.csv", short_run.recording)
    estimate_file(folder / "run.csv", folder / "poses.csv", machine, REQUEST)
    return folder / "run.csv", folder / "poses.csv"


def _assert_same_results(a: Path, b: Path) -> None:
    x, y = read_results(a), read_results(b)
    for name in ("t", "poses", "stds", "lengths", "flags", "covariances"):
        np.testing.assert_array_equal(getattr(x, name), getattr(y, name), err_msg=name)


@pytest.mark.parametrize("fmt", ["npz", *SUFFIX])
def test_every_format_estimates_to_the_csv_paths_poses_bit_for_bit(
        fmt: str, short_run: TwinRun, machine: Machine, baseline: tuple[Path, Path],
        tmp_path: Path) -> None:
    # Every channel is stored as float64, so "identical" is to the bit (no float32 here).
    if fmt == "npz":
        path, channels = tmp_path / "run.npz", {}
        write_recording(path, short_run.recording)
    else:
        path = tmp_path / f"run{SUFFIX[fmt]}"
        channels = write_daq(path, _columns(short_run.recording), fmt)
    request = EstimateRequest(identify=False, channels=channels)
    outcome = estimate_file(path, tmp_path / "poses.csv", Machine.load(
        None, request, hexapod=machine.hexapod, solver=machine.solver), request)
    assert outcome.table  # the reference came through the map
    _assert_same_results(tmp_path / "poses.csv", baseline[1])


def test_a_chunked_estimate_to_parquet_holds_the_csv_numbers_in_row_groups(
        short_run: TwinRun, machine: Machine, tmp_path: Path,
        monkeypatch: pytest.MonkeyPatch) -> None:
    import pyarrow.parquet as pq

    from hexapod.pipeline import service

    # Without a reference the causal pass is written chunk by chunk: small chunks here.
    monkeypatch.setattr(service, "CHUNK_SAMPLES", 1000)
    rec = short_run.recording
    plain = Recording(t=rec.t, encoders=rec.encoders, accels=rec.accels, source="plain")
    csv = estimate_file(plain, tmp_path / "poses.csv", machine, REQUEST, command="c")
    parquet = estimate_file(plain, tmp_path / "poses.parquet", machine, REQUEST, command="c")
    assert (parquet.rows, parquet.flag_counts) == (csv.rows, csv.flag_counts)
    _assert_same_results(tmp_path / "poses.parquet", tmp_path / "poses.csv")
    meta = pq.ParquetFile(tmp_path / "poses.parquet").metadata
    assert meta.num_row_groups == -(-len(rec) // 1000)
    assert read_metadata(tmp_path / "poses.parquet") == read_metadata(tmp_path / "poses.csv")


def test_the_command_line_reads_a_tdms_file_through_channels_and_the_model_file(
        short_run: TwinRun, baseline: tuple[Path, Path], tmp_path: Path,
        capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "run.tdms"
    channels = write_daq(path, _columns(short_run.recording), "tdms")
    # Half the map in the model file's [channels], half on the command line.
    items = sorted(channels.items())
    model = tmp_path / "machine.toml"
    model.write_text("[channels]\n" + "".join(f'{k} = "{v}"\n' for k, v in items[::2]))
    option = ",".join(f"{k}={v}" for k, v in items[1::2])
    assert main(["estimate", str(path), "--config", str(model), "--channels", option,
                 "--no-identify", "--out", str(tmp_path / "poses.parquet")]) == 0
    capsys.readouterr()
    _assert_same_results(tmp_path / "poses.parquet", baseline[1])
    assert main(["estimate", str(path), "--channels", "enc9=X", "--out",
                 str(tmp_path / "p.csv")]) == 2
    assert "--channels enc9: not a recording column" in capsys.readouterr().err


def test_a_stated_unit_and_another_length_units_option_are_refused(
        short_run: TwinRun, machine: Machine, tmp_path: Path) -> None:
    path = tmp_path / "run.h5"
    channels = write_daq(path, _columns(short_run.recording), "hdf5")
    request = EstimateRequest(identify=False, channels=channels, length_units="mm")
    with pytest.raises(ConfigError, match=r"--length-units mm: run.h5 states enc1 in 'm' \(converted "
                                          r"on reading\); expected --length-units left out"):
        estimate_file(path, tmp_path / "p.csv", Machine.load(
            None, request, hexapod=machine.hexapod, solver=machine.solver), request)


def test_a_units_option_that_names_the_stated_unit_is_not_applied_twice(short_run: TwinRun) -> None:
    from hexapod.pipeline.service import convert_units

    rec = short_run.recording
    stated = Recording(t=rec.t, encoders=rec.encoders, accels=rec.accels, source="daq.tdms",
                       stated_units={"t": "ms", **{f"enc{i}": "mm" for i in range(1, 7)}})
    same = convert_units(stated, time_units="ms", length_units="mm")
    np.testing.assert_array_equal(same.t, rec.t)
    np.testing.assert_array_equal(same.encoders, rec.encoders)
    with pytest.raises(ConfigError, match=r"--time-units us: daq.tdms states t in 'ms'"):
        convert_units(stated, time_units="us")
