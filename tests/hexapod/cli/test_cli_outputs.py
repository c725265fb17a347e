"""No command writes onto its inputs; bad outputs, OS errors, pipes and signals end cleanly."""

from __future__ import annotations

import errno
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from hexapod.cli import _files
from hexapod.cli.main import COMMANDS, main

ROOT = Path(__file__).resolve().parents[3]
ENV = {**os.environ, "PYTHONPATH": str(ROOT)}


@pytest.fixture()
def workdir(tmp_path: Path, session_recording: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """A folder with copies of a recording (rec.csv), a result file (res.csv), a config and a
    single-strut recording, as the current directory."""
    (tmp_path / "rec.csv").write_bytes(session_recording.read_bytes())
    (tmp_path / "res.csv").write_text("t,x\n0,1\n")
    (tmp_path / "c.toml").write_text("[strut_bed]\n")
    (tmp_path / "s.csv").write_text("t,encoder,accel\n0,0,0\n0.001,0,0\n")
    (tmp_path / "sub").mkdir()
    monkeypatch.chdir(tmp_path)
    return tmp_path


# (argv, fragment of the first stderr line)
ONTO_INPUT = {
    "estimate-same": (["estimate", "rec.csv", "--out", "rec.csv"], "--out rec.csv: is an input"),
    "estimate-dotted": (["estimate", "rec.csv", "--out", "./sub/../rec.csv"], "is an input"),
    "estimate-symlink": (["estimate", "rec.csv", "--out", "link.csv"], "--out link.csv: is an input"),
    "estimate-config": (["estimate", "rec.csv", "--config", "c.csv", "--out", "c.csv"], "is an input"),
    "strut-same": (["strut", "s.csv", "--out", "s.csv"], "--out s.csv: is an input"),
    "view-html-results": (["view", "res.csv", "--html", "res.csv"], "--html res.csv: is an input"),
    "view-html-reference": (["view", "res.csv", "--reference", "rec.csv", "--html", "rec.csv"],
                            "is an input"),
    "urdf-config": (["urdf", "--config", "c.urdf", "--out", "c.urdf"], "--out c.urdf: is an input"),
    "urdf-closures": (["urdf", "--config", "x.closures.toml", "--out", "x.urdf"],
                      "--out (writes x.closures.toml) x.closures.toml: is an input"),
    "urdf-recording": (["urdf", "--out", "rec.csv"], "suffix '.csv'; expected one of ('.urdf',)"),
    "budget-config": (["budget", "--config", "c.toml", "--out", "c.toml"], "is an input"),
}


@pytest.mark.parametrize("argv, fragment", ONTO_INPUT.values(), ids=ONTO_INPUT.keys())
def test_no_command_writes_onto_its_input(workdir: Path, argv: list[str], fragment: str,
                                          cli, snapshot) -> None:  # type: ignore[no-untyped-def]
    (workdir / "link.csv").symlink_to(workdir / "rec.csv")
    for name in ("c.csv", "c.urdf", "x.closures.toml"):
        (workdir / name).write_text("[geometry]\n")
    before = snapshot(workdir)
    outcome = cli(argv)
    assert outcome.status == 2
    assert outcome.first_error_line.startswith(f"hexapod {argv[0]}: error: ")
    assert fragment in outcome.first_error_line
    assert len(outcome.err.splitlines()) == 1 and outcome.out == ""
    assert snapshot(workdir) == before  # inputs unchanged, nothing new (no temporary file)


BAD_OUTPUT = {
    "simulate-folder": (["simulate", "--out", "sub"], "--out sub: is a folder; expected a file name"),
    "simulate-missing-folder": (["simulate", "--out", "nowhere/r.csv"], "folder nowhere does not exist"),
    "simulate-read-only": (["simulate", "--out", "/proc/r.csv"], "cannot create a file in /proc"),
    "simulate-suffix": (["simulate", "--out", "r.txt"], "suffix '.txt'; expected one of"),
    "simulate-under-a-file": (["simulate", "--out", "rec.csv/r.csv"], "rec.csv is not a folder"),
    "estimate-folder": (["estimate", "rec.csv", "--out", "sub"], "is a folder"),
    "estimate-read-only": (["estimate", "rec.csv", "--out", "/proc/p.csv"], "cannot create a file"),
    "strut-missing-folder": (["strut", "s.csv", "--out", "no/f.csv"], "folder no does not exist"),
    "view-html-folder": (["view", "res.csv", "--html", "sub"], "--html sub: is a folder"),
    "view-html-suffix": (["view", "res.csv", "--html", "page.csv"], "suffix '.csv'; expected one of"),
    "urdf-read-only": (["urdf", "--out", "/proc/h.urdf"], "cannot create a file in /proc"),
    "urdf-folder": (["urdf", "--out", "sub"], "is a folder"),
    "budget-out-file": (["budget", "--out", "rec.csv"], "--out rec.csv: is a file; expected a folder"),
    "budget-figures-file": (["budget", "--out", "b", "--figures", "rec.csv"],
                            "--figures rec.csv: is a file"),
    "budget-read-only": (["budget", "--out", "/proc/b"], "cannot create a file in /proc"),
    "demo-out-file": (["demo", "--out", "rec.csv"], "--out rec.csv: is a file; expected a folder"),
    "demo-under-a-file": (["demo", "--out", "rec.csv/d"], "rec.csv is a file; expected a folder"),
}


@pytest.mark.parametrize("argv, fragment", BAD_OUTPUT.values(), ids=BAD_OUTPUT.keys())
def test_bad_outputs_fail_before_any_work(workdir: Path, argv: list[str], fragment: str,
                                          cli, snapshot) -> None:  # type: ignore[no-untyped-def]
    before = snapshot(workdir)
    started = time.perf_counter()
    outcome = cli(argv)
    assert outcome.status == 2, outcome.err
    assert outcome.first_error_line.startswith(f"hexapod {argv[0]}: error: ")
    assert fragment in outcome.first_error_line
    assert outcome.out == ""  # nothing was computed or announced
    assert time.perf_counter() - started < 5.0
    assert snapshot(workdir) == before
    assert sorted(p.name for p in workdir.iterdir()) == ["c.toml", "rec.csv", "res.csv", "s.csv", "sub"]


def test_a_full_disk_is_one_line(workdir: Path, monkeypatch: pytest.MonkeyPatch,
                                 cli) -> None:  # type: ignore[no-untyped-def]
    import hexapod.urdf_writer

    def full(geometry: object, path: Path, **kwargs: object) -> None:
        raise OSError(errno.ENOSPC, "No space left on device", str(path))

    monkeypatch.setattr(hexapod.urdf_writer, "write_urdf", full)
    outcome = cli(["urdf", "--out", "h.urdf"])
    assert outcome.status == 2
    assert outcome.err == "hexapod urdf: error: h.urdf: No space left on device\n"


def test_ctrl_c_is_status_130(workdir: Path, monkeypatch: pytest.MonkeyPatch,
                              cli) -> None:  # type: ignore[no-untyped-def]
    import hexapod.cli.urdf_command

    def interrupted(args: object) -> int:
        raise KeyboardInterrupt

    monkeypatch.setattr(hexapod.cli.urdf_command, "run", interrupted)
    outcome = cli(["urdf", "--out", "h.urdf"])
    assert (outcome.status, outcome.err) == (130, "hexapod urdf: interrupted\n")


def test_a_closed_stdout_in_process_is_status_141(workdir: Path, monkeypatch: pytest.MonkeyPatch,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    class ClosedPipe:
        def write(self, text: str) -> int:
            raise BrokenPipeError(errno.EPIPE, "Broken pipe")

        def flush(self) -> None:
            raise BrokenPipeError(errno.EPIPE, "Broken pipe")

    monkeypatch.setattr(sys, "stdout", ClosedPipe())
    assert main(["urdf", "--out", "h.urdf"]) == 141
    assert capsys.readouterr().err == ""
    assert (workdir / "h.urdf").is_file()


def test_a_closed_pipe_ends_quietly(workdir: Path) -> None:
    proc = subprocess.Popen([sys.executable, "-m", "hexapod.cli.main", "urdf", "--out", "h.urdf"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=ENV, cwd=workdir)
    assert proc.stdout is not None and proc.stderr is not None
    proc.stdout.close()  # like `| head` exiting before the command prints
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=60) == 141
    assert err == ""


@pytest.mark.parametrize("sub", [None, *[m.rsplit(".", 1)[1].removesuffix("_command") for m in COMMANDS]])
def test_every_help_exits_0(sub: str | None, cli) -> None:  # type: ignore[no-untyped-def]
    outcome = cli(["--help"] if sub is None else [sub, "--help"])
    assert outcome.status == 0 and "usage: hexapod" in outcome.out


def test_building_the_parser_imports_no_numerical_stack() -> None:
    heavy = ("numpy", "scipy", "pinocchio", "casadi", "matplotlib", "meshcat", "hexapod.pipeline")
    code = ("import sys; from hexapod.cli.main import build_parser; build_parser(); "
            f"print(sorted(m for m in {heavy!r} if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=ENV,
                         check=True).stdout
    assert out.strip() == "[]"


def test_help_starts_fast() -> None:
    # The goal is 0.3 s; the bound is loose because the test machine is shared.
    times = []
    for _ in range(3):
        started = time.perf_counter()
        subprocess.run([sys.executable, "-m", "hexapod.cli.main", "--help"], capture_output=True,
                       env=ENV, check=True)
        times.append(time.perf_counter() - started)
    assert sorted(times)[1] < 1.0


def test_the_parser_lists_match_the_packages() -> None:
    from hexapod.cli.view_command import LOOPBACK_HOST
    from hexapod.twin.toolpath import TOOLPATHS
    from hexapod.viewer.server import LOOPBACK_HOST as SERVER_HOST

    assert _files.TOOLPATH_NAMES == TOOLPATHS
    assert LOOPBACK_HOST == SERVER_HOST
