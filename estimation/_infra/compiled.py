"""The compiled-library cache: C source compiled once per machine, shared by every process.

The forward-kinematics Newton step (:mod:`kinematics.forward_codegen`), its
scan (:mod:`kinematics.compiled_scan`), the estimator's step and the
smoother (:mod:`hexapod.pipeline`) compile generated C; each library is keyed
by a hash of its source, so a second process (or a second run) loads it
instead of compiling again.
"""

from __future__ import annotations

import hashlib
import os
import platform
import shutil
import subprocess
import tempfile
from pathlib import Path

__all__ = ["CFLAGS", "cache_dir", "compile_library"]

#: -fno-math-errno lets sqrt compile inline; no flag changes IEEE semantics (NaN stays NaN).
CFLAGS = ("-O3", "-fno-math-errno", "-fPIC", "-shared")


def cache_dir() -> Path:
    """Folder of the compiled Newton functions (created on demand)."""
    root = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(root) / "hexapod-pose" / "casadi"


def compile_library(name: str, source: str) -> Path | None:
    """Compile C ``source`` to a cached shared library ``name_<hash>.so``; None without a compiler.

    The cache key hashes the source with the CasADi version, the machine and
    the compiler flags; a library is written under a temporary name and
    renamed, so concurrent processes never load a partial file.

    Raises
    ------
    OSError, subprocess.SubprocessError
        The compiler failed.
    """
    import casadi  # the generated sources are CasADi's: its version is part of the key

    cc = shutil.which(os.environ.get("CC", "cc")) or shutil.which("gcc")
    if cc is None:
        return None
    key = hashlib.sha256(
        "\n".join([source, casadi.__version__, platform.machine(), cc, *CFLAGS]).encode()
    ).hexdigest()[:20]
    folder = cache_dir()
    folder.mkdir(parents=True, exist_ok=True)
    lib = folder / f"{name}_{key}.so"
    if not lib.exists():
        with tempfile.TemporaryDirectory(dir=folder) as tmp:
            src = Path(tmp) / f"{name}.c"
            src.write_text(source)
            out = Path(tmp) / lib.name
            subprocess.run(
                [cc, *CFLAGS, str(src), "-o", str(out), "-lm"],
                check=True, capture_output=True, timeout=300,
            )
            os.replace(out, lib)
    return lib
