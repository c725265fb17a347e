"""Shared fixtures: the default machine, built once per test session, and the examples' runner."""

from __future__ import annotations

import runpy
import sys
from collections.abc import Callable
from pathlib import Path

import pytest

from hexapod.model import Hexapod

#: The repository's root (the examples live in ``examples/`` below it).
ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="session")
def hexapod() -> Hexapod:
    """The shipped default machine."""
    return Hexapod.default()


@pytest.fixture(scope="session")
def geometry(hexapod: Hexapod):
    """Geometry of the shipped default machine."""
    return hexapod.geometry


@pytest.fixture()
def run_example(capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
                ) -> Callable[..., pytest.CaptureResult[str]]:
    """``run_example(name, *args, cwd=None)``: ``python examples/<name> args`` in this process.

    The script runs as its own ``__main__`` (``runpy``), with ``sys.argv`` as the
    command line would set it, in ``cwd`` if given; its exit status must be 0. Run in
    the test process, it shares the session's built and compiled functions instead
    of building them again in a new interpreter. Returns what it printed.
    """

    def run(name: str, *args: object, cwd: Path | None = None) -> pytest.CaptureResult[str]:
        script = ROOT / "examples" / name
        if cwd is not None:
            monkeypatch.chdir(cwd)
        monkeypatch.setattr(sys, "argv", [str(script), *(str(a) for a in args)])
        capsys.readouterr()
        with pytest.raises(SystemExit) as stopped:
            runpy.run_path(str(script), run_name="__main__")
        printed = capsys.readouterr()
        assert stopped.value.code == 0, printed.err
        return printed

    return run
