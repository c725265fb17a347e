"""One small simulated recording per session, and helpers to run the CLI in-process."""

from __future__ import annotations

import hashlib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import pytest

from hexapod.cli.main import main


@dataclass(frozen=True)
class Outcome:
    """What one command line did: exit status, stdout, the first stderr line."""

    status: int
    out: str
    err: str

    @property
    def first_error_line(self) -> str:
        return self.err.splitlines()[0] if self.err else ""


@pytest.fixture()
def cli(capsys: pytest.CaptureFixture[str]) -> Callable[[list[str]], Outcome]:
    """``cli(argv)`` runs ``hexapod argv`` in this process and returns what it did."""

    def run(argv: list[str]) -> Outcome:
        capsys.readouterr()
        status = main([str(a) for a in argv])
        captured = capsys.readouterr()
        return Outcome(status, captured.out, captured.err)

    return run


@pytest.fixture()
def snapshot() -> Callable[[Path], dict[str, str]]:
    """``snapshot(folder)``: relative name -> SHA-256 of every file below ``folder``, hidden
    temporary files included (equal snapshots: no input changed, nothing was left behind)."""

    def take(folder: Path) -> dict[str, str]:
        return {p.relative_to(folder).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest()
                for p in folder.rglob("*") if p.is_file()}

    return take


@pytest.fixture(scope="session")
def session_recording(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A 4 mm circle of the twin with short rests (about 1.8 s at 1 kHz), as CSV."""
    path = tmp_path_factory.mktemp("session") / "rec.csv"
    status = main(["simulate", "--toolpath", "circle", "--radius-mm", "4", "--dwell-s", "0.15",
                   "--seed", "11", "--out", str(path)])
    assert status == 0
    return path


@pytest.fixture(scope="session")
def session_results(session_recording: Path) -> Path:
    """``hexapod estimate`` of the session recording (causal), as CSV."""
    path = session_recording.with_name("poses.csv")
    assert main(["estimate", str(session_recording), "--out", str(path)]) == 0
    return path
