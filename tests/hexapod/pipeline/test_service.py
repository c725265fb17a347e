"""One service estimates a recording: the pre-pass and the FK solver are built once per
recording, and the command line, a folder and the API give the same numbers."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from hexapod.cli.main import main
from hexapod.io import read_results, write_recording
from hexapod.io.recording import Recording
from hexapod.pipeline import prepass as prepass_module
from hexapod.pipeline.service import EstimateRequest, Machine, estimate_file
from hexapod.twin.hexapod_twin import TwinRun
from kinematics.forward import ForwardSolver


@pytest.fixture()
def counted(monkeypatch: pytest.MonkeyPatch) -> dict[str, int]:
    """Counts of pre-passes (their one expensive step) and of FK solvers built."""
    counts = {"prepass": 0, "solver": 0}
    corrected = prepass_module.corrected_accelerations
    build = ForwardSolver.from_model.__func__  # type: ignore[attr-defined]

    def counting_prepass(*args, **kwargs):  # type: ignore[no-untyped-def]
        counts["prepass"] += 1
        return corrected(*args, **kwargs)

    def counting_build(cls, *args, **kwargs):  # type: ignore[no-untyped-def]
        counts["solver"] += 1
        return build(cls, *args, **kwargs)

    monkeypatch.setattr(prepass_module, "corrected_accelerations", counting_prepass)
    monkeypatch.setattr(ForwardSolver, "from_model", classmethod(counting_build))
    return counts


@pytest.fixture(scope="module")
def referenced(short_run: TwinRun, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The short twin run with its reference poses, as CSV."""
    path = tmp_path_factory.mktemp("service") / "run.csv"
    rec = short_run.recording
    assert rec.reference is not None
    write_recording(path, rec)
    return path


def test_estimate_with_reference_and_ablation_builds_one_prepass_and_one_solver(
        referenced: Path, tmp_path: Path, counted: dict[str, int],
        capsys: pytest.CaptureFixture[str]) -> None:
    # Identification, two couplings, smoother and the table: once each what they share.
    status = main(["estimate", str(referenced), "--out", str(tmp_path / "poses.csv"),
                   "--smooth", "--ablation"])
    assert status == 0
    text = capsys.readouterr().out
    assert "identified on run.csv" in text and "fused, smoothed, no coupling" in text
    assert counted == {"prepass": 1, "solver": 1}


def test_a_folder_builds_the_machine_once_and_a_prepass_per_recording(
        referenced: Path, tmp_path: Path, counted: dict[str, int],
        capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch) -> None:
    import threading

    from hexapod import fleet

    # A fresh worker: no machine cached by an earlier test in this process.
    monkeypatch.setattr(fleet, "_LOCAL", threading.local())
    inputs = tmp_path / "runs"
    inputs.mkdir()
    for name in ("a.csv", "b.csv"):
        (inputs / name).write_bytes(referenced.read_bytes())
        (inputs / (name + ".json")).write_bytes(referenced.with_name("run.csv.json").read_bytes())
    assert main(["estimate", str(inputs), "--out", str(tmp_path / "out"), "--processes", "1",
                 "--no-identify"]) == 0
    capsys.readouterr()
    assert counted == {"prepass": 2, "solver": 1}


def test_the_service_gives_the_command_lines_numbers(referenced: Path, tmp_path: Path,
                                                     capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["estimate", str(referenced), "--out", str(tmp_path / "cli.csv")]) == 0
    capsys.readouterr()
    request = EstimateRequest()
    outcome = estimate_file(referenced, tmp_path / "api.csv", Machine.load(None, request), request)
    assert outcome.key == "fused, causal" and outcome.identification is not None
    assert set(outcome.table) == {"encoder only (FK)", "fused, causal"}
    cli, api = read_results(tmp_path / "cli.csv"), read_results(outcome.path)
    np.testing.assert_array_equal(cli.poses, api.poses)
    np.testing.assert_array_equal(cli.flags, api.flags)


def test_a_recording_object_needs_no_file(short_run: TwinRun, tmp_path: Path) -> None:
    rec = short_run.recording
    plain = Recording(t=rec.t, encoders=rec.encoders, accels=rec.accels, source="in memory")
    request = EstimateRequest(identify=False)
    outcome = estimate_file(plain, tmp_path / "poses.csv", Machine.load(None, request), request)
    # No reference, causal: written in chunks; the conservative model flags every row.
    assert outcome.rows == len(rec) and outcome.table == {}
    assert outcome.flag_counts.get("NO_MODEL") == len(rec)


def test_a_bad_unit_names_the_field() -> None:
    with pytest.raises(Exception, match="time_units: 'min'"):
        EstimateRequest(time_units="min")


def test_model_is_the_whole_machine_file_on_the_command_line_and_in_the_api(
        referenced: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    # A commissioned file: identified strut models and calibrated length offsets. `--model`
    # once ran its strut models and silently dropped the rest of it.
    import tomli_w
    import tomllib

    from hexapod.config import load_config
    from hexapod.io import read_recording
    from hexapod.model import Hexapod
    from hexapod.pipeline import PoseEstimator

    identified = tmp_path / "identified.toml"
    assert main(["identify", str(referenced), "--out", str(identified)]) == 0
    tables = tomllib.loads(identified.read_text())
    tables["calibration"] = {"length_offsets_m": [2e-5, -1e-5, 0.0, 3e-5, 0.0, -2e-5]}
    machine = tmp_path / "machine.toml"
    machine.write_text(tomli_w.dumps(tables))
    outs = {}
    for name, option in (("model", "--model"), ("config", "--config")):
        assert main(["estimate", str(referenced), "--out", str(tmp_path / f"{name}.csv"),
                     option, str(machine)]) == 0
        outs[name] = read_results(tmp_path / f"{name}.csv")
    assert main(["estimate", str(referenced), "--out", str(tmp_path / "plain.csv"),
                 "--model", str(identified)]) == 0
    capsys.readouterr()
    plain = read_results(tmp_path / "plain.csv")
    np.testing.assert_array_equal(outs["model"].poses, outs["config"].poses)
    assert np.abs(outs["model"].poses[:, :3] - plain.poses[:, :3]).max() > 5e-6  # offsets applied
    config = load_config(machine)
    api = PoseEstimator(Hexapod.from_geometry(config.geometry), config).run(
        read_recording(referenced))
    np.testing.assert_allclose(api.poses, outs["model"].poses, rtol=0, atol=1e-12)


def test_two_different_model_files_are_refused(referenced: Path, tmp_path: Path,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    a, b = tmp_path / "a.toml", tmp_path / "b.toml"
    a.write_text("")
    b.write_text("")
    assert main(["estimate", str(referenced), "--out", str(tmp_path / "p.csv"),
                 "--model", str(a), "--config", str(b)]) == 2
    err = capsys.readouterr().err
    assert "two model files" in err and "a.toml" in err and "b.toml" in err
    assert not (tmp_path / "p.csv").exists()


def test_run_leaves_the_estimator_as_it_found_it(short_run: TwinRun) -> None:
    # Two runs of two recordings are two independent estimates: the first run's identified
    # model once stayed in the estimator, and the second recording was never identified.
    from hexapod.model import Hexapod
    from hexapod.pipeline import PoseEstimator

    hexapod = Hexapod.default()
    rec = short_run.recording
    first, second = rec.slice(0, 1300), rec.slice(1300, len(rec))
    est = PoseEstimator(hexapod)
    settings, dt = est.settings, est.dt
    est.run(first)
    found_first = est.last_identification
    again = est.run(second)
    assert est.settings is settings and est.dt == dt and not est.state.started
    assert est.last_identification is not found_first
    fresh = PoseEstimator(hexapod).run(second)
    np.testing.assert_array_equal(again.poses, fresh.poses)


def test_identify_machine_without_a_machine_names_it(short_run: TwinRun) -> None:
    from estimation.errors import ConfigError
    from hexapod.pipeline import identify_machine

    with pytest.raises(ConfigError, match=r"hexapod: None; expected a hexapod\.Hexapod"):
        identify_machine(None, short_run.recording)  # type: ignore[arg-type]


def test_a_switch_that_is_not_a_bool_and_complex_readings_are_refused(short_run: TwinRun) -> None:
    from estimation.errors import ConfigError, DataError
    from hexapod.model import Hexapod
    from hexapod.pipeline import PoseEstimator

    est = PoseEstimator(Hexapod.default())
    with pytest.raises(ConfigError, match="smooth: 'no'; expected True or False"):
        est.run(short_run.recording, smooth="no")  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="ablation: 1; expected True or False"):
        EstimateRequest(ablation=1)  # type: ignore[arg-type]
    with pytest.raises(DataError, match="expected \\(6,\\) real numbers"):
        est.step(0.0, np.full(6, 1.0 + 1e-3j), np.zeros(6))
    rec = short_run.recording
    with pytest.raises(DataError, match="holds complex numbers"):
        Recording(t=rec.t, encoders=rec.encoders + 0j, accels=rec.accels, source="c")
