"""Writes never land on an input, are all or nothing, and leave no temporary file."""

from __future__ import annotations

import errno
import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from hexapod.errors import HexapodError
from hexapod.io import OutputError, atomic_write, check_output, check_output_folder, write_table_atomic


@pytest.fixture()
def source(tmp_path: Path) -> Path:
    path = tmp_path / "rec.csv"
    path.write_text("t,a\n0,1\n")
    return path


@pytest.mark.parametrize("spell", ["same", "relative", "dotted", "symlink", "hardlink"])
def test_an_input_is_never_an_output(source: Path, spell: str, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(source.parent)
    target = {
        "same": source,
        "relative": Path("rec.csv"),
        "dotted": source.parent / "." / ".." / source.parent.name / "rec.csv",
        "symlink": source.parent / "link.csv",
        "hardlink": source.parent / "hard.csv",
    }[spell]
    if spell == "symlink":
        target.symlink_to(source)
    if spell == "hardlink":
        os.link(source, target)
    with pytest.raises(OutputError, match=r"--out .*: is an input of this command"):
        check_output(target, inputs=[source])
    assert source.read_text() == "t,a\n0,1\n"


@pytest.mark.parametrize("case, match", [
    ("folder", r"is a folder; expected a file name"),
    ("missing-folder", r"folder .*nowhere does not exist"),
    ("parent-is-file", r"is not a folder"),
    ("suffix", r"suffix '\.txt'; expected one of \('\.csv', '\.npz'\)"),
    ("read-only-fs", r"cannot create a file in /proc"),
])
def test_bad_targets_are_refused_before_any_work(tmp_path: Path, source: Path, case: str,
                                                  match: str) -> None:
    target = {
        "folder": tmp_path,
        "missing-folder": tmp_path / "nowhere" / "out.csv",
        "parent-is-file": source / "out.csv",
        "suffix": tmp_path / "out.txt",
        "read-only-fs": Path("/proc/out.csv"),
    }[case]
    with pytest.raises(OutputError, match=match) as info:
        check_output(target, suffixes=(".csv", ".npz"))
    assert isinstance(info.value, HexapodError) and isinstance(info.value, OSError)


def test_unwritable_folder_is_found_by_trying(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import tempfile

    def refuse(*args: object, **kwargs: object) -> None:
        raise PermissionError(errno.EACCES, "Permission denied")

    monkeypatch.setattr(tempfile, "TemporaryFile", refuse)
    with pytest.raises(OutputError, match=r"cannot create a file in .* \(Permission denied\); "
                                          r"expected a writable folder"):
        check_output(tmp_path / "out.csv")


def test_output_folder_checks(tmp_path: Path, source: Path) -> None:
    assert check_output_folder(tmp_path / "new" / "deeper") == tmp_path / "new" / "deeper"
    with pytest.raises(OutputError, match=r"rec\.csv: is a file; expected a folder"):
        check_output_folder(source)
    with pytest.raises(OutputError, match=r"is a file; expected a folder"):
        check_output_folder(source / "sub")
    with pytest.raises(OutputError, match=r"is an input of this command"):
        check_output_folder(tmp_path, inputs=[tmp_path])


def test_an_exception_inside_the_write_keeps_the_old_file(tmp_path: Path, source: Path) -> None:
    with pytest.raises(RuntimeError, match="boom"), atomic_write(source) as handle:
        handle.write("half")
        raise RuntimeError("boom")
    assert source.read_text() == "t,a\n0,1\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["rec.csv"]


def test_a_full_disk_is_an_output_error_and_leaves_nothing(tmp_path: Path,
                                                           monkeypatch: pytest.MonkeyPatch) -> None:
    def full(*args: object, **kwargs: object) -> None:
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(np, "savetxt", full)
    with pytest.raises(OutputError, match=r"out\.csv: cannot write \(No space left on device\)"):
        write_table_atomic(tmp_path / "out.csv", {"a": np.zeros(3)})
    assert list(tmp_path.iterdir()) == []


def test_signal_handlers_are_restored_after_the_write(tmp_path: Path) -> None:
    before = signal.getsignal(signal.SIGTERM), signal.getsignal(signal.SIGINT)
    with atomic_write(tmp_path / "a.txt") as handle:
        assert signal.getsignal(signal.SIGTERM) is not before[0]
        handle.write("x")
    assert (signal.getsignal(signal.SIGTERM), signal.getsignal(signal.SIGINT)) == before


@pytest.mark.parametrize("signum, status", [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_a_signal_during_the_write_removes_the_temporary_file(tmp_path: Path, signum: int,
                                                              status: int) -> None:
    script = textwrap.dedent(f"""
        import sys, time
        import numpy as np
        from hexapod.cli.main import main
        real = np.savetxt
        def slow(handle, *args, **kwargs):
            handle.write("0,1\\n" * 1000)
            handle.flush()
            print("writing", flush=True)
            time.sleep(30)
        np.savetxt = slow
        sys.exit(main(["simulate", "--radius-mm", "1", "--dwell-s", "0.05",
                       "--out", {str(tmp_path / "rec.csv")!r}]))
    """)
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[3])}
    proc = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env)
    assert proc.stdout is not None
    assert proc.stdout.readline().strip() == "writing"
    proc.send_signal(signum)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == status
    assert "Traceback" not in err
    assert list(tmp_path.iterdir()) == []


def test_a_bad_mode_is_an_output_error(tmp_path: Path) -> None:
    with pytest.raises(OutputError, match=r"mode: 'a'; expected 'w' \(text\) or 'wb' \(bytes\)"):
        with atomic_write(tmp_path / "x.txt", "a"):
            pass


def test_a_figure_is_written_atomically_in_its_suffix_format(tmp_path: Path) -> None:
    from matplotlib.figure import Figure

    from hexapod.io.safe_write import save_figure

    fig = Figure(figsize=(2, 2))
    fig.subplots().plot([0, 1], [1, 0])
    assert save_figure(fig, tmp_path / "a.png", dpi=50) == tmp_path / "a.png"
    assert (tmp_path / "a.png").read_bytes().startswith(b"\x89PNG")
    save_figure(fig, tmp_path / "b.svg")
    assert b"<svg" in (tmp_path / "b.svg").read_bytes()
    # A failing save (an unknown format) leaves the old file and no temporary file.
    (tmp_path / "c.nope").write_text("old")
    with pytest.raises(ValueError, match="nope"):
        save_figure(fig, tmp_path / "c.nope")
    assert (tmp_path / "c.nope").read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.png", "b.svg", "c.nope"]
