"""Fleet estimation: serial, local processes and a Dask cluster give the same result files;
a bad file is reported by name without stopping the others; one solver per worker."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from hexapod import DataError, Hexapod
from hexapod.fleet import cached_machine, estimate_file, estimate_many, resolve_recordings
from hexapod.io import read_results, write_recording
from hexapod.twin import HexapodTwinSpec, simulate_hexapod
from hexapod.twin.toolpath import linear_move

N_FILES = 3


def count_samples(path, out_path):
    """A job for the failure test: no estimation, just the recording's length."""
    from hexapod.io import read_recording

    return {"samples": len(read_recording(path))}


@pytest.fixture(scope="module")
def recordings(tmp_path_factory):
    """Three short recordings (a 5 mm move with dwells, different sensor noise)."""
    hexapod = Hexapod.default()
    spec = HexapodTwinSpec()
    g = hexapod.geometry
    home = g.T_base_home * g.T_platform_tcp
    dt = 1.0 / (spec.struts[0].sample_rate_hz * spec.struts[0].oversample)
    move = linear_move(home, home * pin.SE3(np.eye(3), np.array([0.005, 0.0, 0.0])),
                       spec.limits, dt=dt, dwell=0.3)
    folder = tmp_path_factory.mktemp("fleet_in")
    _, solver = cached_machine()
    for k in range(N_FILES):
        run = simulate_hexapod(hexapod, move, spec, seed=k, solver=solver)
        write_recording(folder / f"run{k}.csv", run.recording)
    return folder


def result_arrays(folder):
    out = {}
    for path in sorted(folder.glob("*.csv")):
        r = read_results(path)
        out[path.name] = np.column_stack([r.t, r.poses, r.stds, r.lengths, r.flags])
    return out


@pytest.fixture(scope="module")
def serial(recordings, tmp_path_factory):
    out = tmp_path_factory.mktemp("fleet_serial")
    report = estimate_many(recordings, out, processes=1, progress=False)
    return report, result_arrays(out)


def test_serial_writes_one_result_per_recording(recordings, serial):
    report, arrays = serial
    assert report.backend == "serial" and not report.failed
    assert sorted(arrays) == [f"run{k}.csv" for k in range(N_FILES)]
    for f in report.files:
        assert f.ok and f.samples == len(arrays[f.out_path.name]) > 500 and f.wall_s > 0
    # the default job is the single-file pipeline: the same numbers as calling it directly
    direct = recordings.parent / "direct.csv"
    estimate_file(recordings / "run1.csv", direct)
    r = read_results(direct)
    np.testing.assert_array_equal(np.column_stack([r.t, r.poses, r.stds, r.lengths, r.flags]),
                                  arrays["run1.csv"])


def test_dask_cluster_gives_the_same_numbers_as_serial(recordings, serial, tmp_path):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        report = estimate_many(str(recordings / "run*.csv"), tmp_path, client=client,
                               progress=False)
    assert report.backend == "dask" and not report.failed
    assert [f.path.name for f in report.files] == [f.path.name for f in serial[0].files]
    got = result_arrays(tmp_path)
    assert got.keys() == serial[1].keys()
    for name, arr in serial[1].items():
        np.testing.assert_array_equal(got[name], arr)


def test_process_pool_gives_the_same_numbers_as_serial(recordings, serial, tmp_path):
    report = estimate_many([recordings / "run0.csv", recordings / "run2.csv"], tmp_path,
                           processes=2, progress=False)
    assert report.backend == "2 processes" and not report.failed
    got = result_arrays(tmp_path)
    for name in ("run0.csv", "run2.csv"):
        np.testing.assert_array_equal(got[name], serial[1][name])


def test_a_bad_file_is_reported_and_the_rest_run(recordings, tmp_path, capsys):
    folder = tmp_path / "in"
    folder.mkdir()
    (folder / "good.csv").write_text((recordings / "run0.csv").read_text())
    (folder / "broken.csv").write_text("t,enc1\n0.0,not-a-number\n")
    report = estimate_many(folder, tmp_path / "out", job=count_samples, processes=1,
                           progress=True)
    by_name = {f.path.name: f for f in report.files}
    assert by_name["good.csv"].ok and by_name["good.csv"].samples > 500
    bad = by_name["broken.csv"]
    assert not bad.ok and bad.error.startswith("DataError: ") and "\n" not in bad.error
    assert "broken.csv" in bad.error
    assert "broken.csv: FAILED DataError" in capsys.readouterr().err
    assert "FAILED" in report.format_table() and report.to_dict()["failed"] == 1


def test_inputs_are_checked(recordings, tmp_path):
    with pytest.raises(DataError, match="no recording"):
        resolve_recordings(str(tmp_path / "*.npz"))
    with pytest.raises(DataError, match=r"not found: .*nothere\.csv"):
        resolve_recordings([recordings / "run0.csv", tmp_path / "nothere.csv"])
    other = tmp_path / "b"
    other.mkdir()
    (other / "run0.csv").write_text("x")
    with pytest.raises(DataError, match="several inputs named run0"):
        estimate_many([recordings / "run0.csv", other / "run0.csv"], tmp_path / "o",
                      processes=1, progress=False)


def test_the_solver_is_built_once_per_worker_thread():
    hexapod, solver = cached_machine()
    assert cached_machine() == (hexapod, solver)
    import threading

    other = []
    t = threading.Thread(target=lambda: other.append(cached_machine()[1]))
    t.start()
    t.join()
    assert other[0] is not solver
