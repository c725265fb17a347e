"""Estimate many recordings at once: serially, on local processes, or on a Dask cluster.

:func:`estimate_many` runs one *job* per recording and writes one result file per input
into an output folder. A job is any picklable callable ``job(path, out_path) -> dict``
returning a small summary (plain values; ``"samples"`` is reported when present); the
default, :func:`estimate_file`, is the causal :meth:`PoseEstimator.run` on the default
machine, written in the result format of ``hexapod estimate``. A job that raises does
not stop the others: its file is reported as failed, by name, with the one-line error.

Where the jobs run:

- ``client`` (a ``dask.distributed.Client``): one task per file on its workers. The
  workers must see the input and output paths (a shared file system on a cluster);
- otherwise a ``concurrent.futures.ProcessPoolExecutor`` of ``processes`` workers
  (default: one per CPU), started with ``spawn`` so no worker inherits the parent's
  threads or compiled-code handles, each with one BLAS thread
  (:data:`WORKER_ENVIRONMENT`);
- ``processes=1``: serially in this process.

Each worker builds the machine and its forward-kinematics solver once (a cache keyed by
the geometry, per thread, because a solver's call buffers are not thread-safe), not
once per file. Every backend runs the same job on the same file, so the numbers are the
same as serial.
"""

from __future__ import annotations

import glob
import json
import os
import sys
import threading
import time
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import Future, ProcessPoolExecutor, as_completed
from contextlib import contextmanager
from dataclasses import dataclass, field
from multiprocessing import get_context
from pathlib import Path
from typing import TYPE_CHECKING, Any

from estimation.errors import ConfigError, DataError

if TYPE_CHECKING:
    from hexapod.model import Hexapod
    from hexapod.pipeline.service import EstimateRequest, Machine
    from kinematics.forward import ForwardSolver

#: Suffixes of the recordings picked up from a directory (``hexapod.io.RECORDING_SUFFIXES``,
#: which a test holds equal: the DAQ formats too).
RECORDING_SUFFIXES = (".csv", ".npz", ".parquet", ".tdms", ".mf4", ".mdf", ".h5", ".hdf5")
#: Suffixes a result may be written with.
RESULT_SUFFIXES = (".csv", ".npz", ".parquet")

#: Thread-pool sizes given to spawned workers unless the user set them: one BLAS/OpenMP
#: thread per worker, as Dask's nanny does, since the workers already fill the cores.
WORKER_ENVIRONMENT = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}

Job = Callable[[Path, Path], dict[str, Any]]

_LOCAL = threading.local()


def cached_machine(hexapod: Hexapod | None = None) -> tuple[Hexapod, ForwardSolver]:
    """The machine (default: :meth:`Hexapod.default`) and its FK solver, built once per thread.

    Building a solver generates (and may compile) code; a fleet worker runs many files on
    the same machine, so it keeps one per geometry. Keyed per thread because a solver is
    not thread-safe and a Dask worker may run tasks in threads.
    """
    from hexapod.model import Hexapod
    from kinematics.forward import ForwardSolver

    if not hasattr(_LOCAL, "machines"):
        _LOCAL.machines = {}
    cache: dict[str, tuple[Hexapod, ForwardSolver]] = _LOCAL.machines
    key = "default" if hexapod is None else json.dumps(hexapod.geometry.to_dict(), sort_keys=True)
    if key not in cache:
        machine = Hexapod.default() if hexapod is None else hexapod
        solver = ForwardSolver.from_model(machine.model, home=machine.geometry.home_pose)
        cache[key] = (machine, solver)
    return cache[key]


def estimate_file(path: Path, out_path: Path, *, config: str | None = None,
                  smooth: bool = False, request: EstimateRequest | None = None) -> dict[str, Any]:
    """The default job: the pose estimate of one recording, as ``hexapod estimate`` makes it.

    :func:`hexapod.pipeline.service.estimate_file` of ``path`` on the machine of the
    model file ``config`` (default: the shipped one), asked as ``request`` (default: the
    causal estimate, or the smoothed one with ``smooth``), written to ``out_path`` (the
    format of ``hexapod estimate``, the identification in its metadata). The machine and
    its FK solver are built once per worker thread and model file. Pass options with
    :func:`functools.partial` (the job stays picklable). Returns ``{"samples", "flagged"}``.
    """
    from dataclasses import replace

    from hexapod.pipeline.service import EstimateRequest
    from hexapod.pipeline.service import estimate_file as estimate

    request = EstimateRequest(smooth=smooth) if request is None else request
    # One bar per worker would interleave with the fleet's own over the files.
    request = replace(request, progress=False) if request.progress is None else request
    kind = "smoothed" if request.smooth else "causal"
    outcome = estimate(path, out_path, _machine(config, request), request,
                       command=f"hexapod fleet {Path(path).name}: fused, {kind}")
    return outcome.summary()


def _machine(config: str | None, request: EstimateRequest) -> Machine:
    """The service's machine of ``config`` for ``request``, built once per thread (a file
    changed on disk is read again)."""
    from hexapod.config import load_config
    from hexapod.model import Hexapod
    from hexapod.pipeline.service import Machine, model_file_of

    path = model_file_of(config, request.model)  # --model and --config name one file
    stamp = None if path is None else os.stat(path).st_mtime_ns
    key = (config, stamp, request)
    if not hasattr(_LOCAL, "services"):
        _LOCAL.services = {}
    cache: dict[Any, Machine] = _LOCAL.services
    if key not in cache:
        geometry = load_config(path).geometry
        hexapod, solver = cached_machine(None if path is None else Hexapod.from_geometry(geometry))
        cache[key] = Machine.load(config, request, hexapod=hexapod, solver=solver)
    return cache[key]


@dataclass(frozen=True)
class FileOutcome:
    """What happened to one recording.

    Attributes
    ----------
    path, out_path
        The recording and its result file.
    ok
        True when the job returned; False when it raised (``error`` says what).
    samples
        ``summary["samples"]`` when the job reported it, else 0.
    wall_s
        Wall time of the job in its worker [s].
    error
        ``"ExceptionType: first line of the message"``, or None.
    summary
        What the job returned (empty on failure).
    """

    path: Path
    out_path: Path
    ok: bool
    samples: int
    wall_s: float
    error: str | None = None
    summary: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class FleetReport:
    """Per-file outcomes of :func:`estimate_many`, in input order, and the total wall time [s]."""

    files: tuple[FileOutcome, ...]
    wall_s: float
    backend: str

    @property
    def failed(self) -> tuple[FileOutcome, ...]:
        """The outcomes whose job raised."""
        return tuple(f for f in self.files if not f.ok)

    @property
    def samples(self) -> int:
        """Samples estimated over all successful files."""
        return sum(f.samples for f in self.files if f.ok)

    def to_dict(self) -> dict[str, Any]:
        """Plain-data form (for JSON): backend, wall time, and one table per file."""
        return {
            "backend": self.backend, "wall_s": self.wall_s, "samples": self.samples,
            "failed": len(self.failed),
            "files": [{"path": str(f.path), "out_path": str(f.out_path), "ok": f.ok,
                       "samples": f.samples, "wall_s": f.wall_s, "error": f.error,
                       "summary": f.summary} for f in self.files],
        }

    def format_table(self) -> str:
        """One line per file (status, samples, wall time, error) and a total line."""
        width = max([len(f.path.name) for f in self.files] + [4])
        lines = [f"{'file':<{width}}  status  samples  wall [s]"]
        for f in self.files:
            status = "ok" if f.ok else "FAILED"
            line = f"{f.path.name:<{width}}  {status:<6}  {f.samples:>7}  {f.wall_s:>8.2f}"
            lines.append(line + ("" if f.ok else f"  {f.error}"))
        lines.append(f"{len(self.files) - len(self.failed)}/{len(self.files)} files ok, "
                     f"{self.samples} samples, {self.wall_s:.2f} s ({self.backend})")
        return "\n".join(lines)


def resolve_recordings(paths: str | os.PathLike[str] | Iterable[str | os.PathLike[str]]
                       ) -> list[Path]:
    """The recordings named by a directory (its ``.csv``/``.npz`` files), a glob, or a list.

    Raises
    ------
    DataError
        Nothing matched, or a listed file does not exist.
    """
    if isinstance(paths, str | os.PathLike):
        text = os.fspath(paths)
        if Path(text).is_dir():
            found = sorted(p for p in Path(text).iterdir()
                           if p.is_file() and p.suffix.lower() in RECORDING_SUFFIXES)
        elif glob.has_magic(text):
            found = [Path(p) for p in sorted(glob.glob(text)) if Path(p).is_file()]
        else:
            found = [Path(text)]
        source = text
    else:
        found = [Path(p) for p in paths]
        source = "the list"
    if not found:
        raise DataError(f"paths: no recording ({', '.join(RECORDING_SUFFIXES)}) in {source!r}")
    missing = [str(p) for p in found if not p.is_file()]
    if missing:
        raise DataError(f"paths: {len(missing)} file(s) not found: {', '.join(missing[:5])}")
    return found


@contextmanager
def _worker_environment() -> Iterator[None]:
    """Set :data:`WORKER_ENVIRONMENT` (where unset) while worker processes are spawned."""
    added = {k: v for k, v in WORKER_ENVIRONMENT.items() if k not in os.environ}
    os.environ.update(added)
    try:
        yield
    finally:
        for k in added:
            os.environ.pop(k, None)


def _failed(path: Path, out_path: Path, exc: BaseException, wall_s: float) -> FileOutcome:
    lines = str(exc).strip().splitlines()
    error = f"{type(exc).__name__}: {lines[0]}" if lines else type(exc).__name__
    return FileOutcome(path, out_path, False, 0, wall_s, error)


def _run_one(job: Job, path: Path, out_path: Path) -> FileOutcome:
    """Run ``job`` on one file, turning an exception into a failed outcome."""
    t0 = time.perf_counter()
    try:
        summary = dict(job(path, out_path))
    except Exception as exc:  # one bad file must not stop the fleet
        return _failed(path, out_path, exc, time.perf_counter() - t0)
    return FileOutcome(path, out_path, True, int(summary.get("samples", 0)),
                       time.perf_counter() - t0, None, summary)


def estimate_many(
    paths: str | os.PathLike[str] | Iterable[str | os.PathLike[str]],
    out_dir: str | os.PathLike[str],
    *,
    job: Job | None = None,
    client: Any = None,
    processes: int | None = None,
    progress: bool = True,
    suffix: str = ".csv",
) -> FleetReport:
    """Run ``job`` on every recording and write one result per input into ``out_dir``.

    Parameters
    ----------
    paths
        A directory (its recording files, :data:`RECORDING_SUFFIXES`), a glob pattern, or a
        list of files.
    out_dir
        Output folder (created); the result of ``name.ext`` is ``name`` + ``suffix``.
    job
        Picklable ``job(path, out_path) -> dict``; default :func:`estimate_file`.
    client
        A ``dask.distributed.Client`` to run the jobs on; None: local processes.
    processes
        Local worker processes when no client is given (default one per CPU); 1: serial.
    progress
        Show a tqdm bar over the files and print each failure as it happens.
    suffix
        ``".csv"``, ``".npz"`` or ``".parquet"`` (the chunked format for long runs).

    Returns
    -------
    FleetReport
        One :class:`FileOutcome` per input, in input order; failures do not raise.

    Raises
    ------
    DataError
        No recording found, a listed file missing, or two inputs with the same name stem
        (their results would overwrite each other).
    ConfigError
        ``processes`` < 1 or an unknown ``suffix``.
    """
    from tqdm import tqdm

    files = resolve_recordings(paths)
    if suffix not in RESULT_SUFFIXES:
        raise ConfigError(f"suffix: {suffix!r}; expected one of {RESULT_SUFFIXES}")
    if processes is not None and processes < 1:
        raise ConfigError(f"processes: {processes}; expected >= 1 (1: serial)")
    stems = [p.stem for p in files]
    clash = sorted({s for s in stems if stems.count(s) > 1})
    if clash:
        raise DataError(f"paths: several inputs named {', '.join(clash[:5])}; their results "
                        f"in out_dir would overwrite each other")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    targets = [out / (p.stem + suffix) for p in files]
    job = estimate_file if job is None else job
    outcomes: dict[int, FileOutcome] = {}
    bar = tqdm(total=len(files), unit="file", disable=not progress)

    def done(i: int, future: Any) -> None:
        try:
            outcome = future.result()
        except Exception as exc:  # the worker died (or the task was lost), not the job
            outcome = _failed(files[i], targets[i], exc, float("nan"))
        outcomes[i] = outcome
        if not outcome.ok and progress:
            tqdm.write(f"{outcome.path.name}: FAILED {outcome.error}", file=sys.stderr)
        bar.update(1)

    t0 = time.perf_counter()
    try:
        if client is not None:
            from distributed import as_completed as dask_completed

            backend = "dask"
            futures = {client.submit(_run_one, job, p, o, pure=False): i
                       for i, (p, o) in enumerate(zip(files, targets, strict=True))}
            for future in dask_completed(futures):
                done(futures[future], future)
        elif processes == 1 or len(files) == 1:
            backend = "serial"
            for i, (p, o) in enumerate(zip(files, targets, strict=True)):
                ran = Future()
                ran.set_result(_run_one(job, p, o))
                done(i, ran)
        else:
            n = min(processes or os.cpu_count() or 1, len(files))
            backend = f"{n} processes"
            with ProcessPoolExecutor(n, mp_context=get_context("spawn")) as pool:
                with _worker_environment():  # the pool spawns its workers on submit
                    pending = {pool.submit(_run_one, job, p, o): i
                               for i, (p, o) in enumerate(zip(files, targets, strict=True))}
                for future in as_completed(pending):
                    done(pending[future], future)
    finally:
        bar.close()
    return FleetReport(tuple(outcomes[i] for i in range(len(files))),
                       time.perf_counter() - t0, backend)


__all__ = [
    "RECORDING_SUFFIXES",
    "RESULT_SUFFIXES",
    "WORKER_ENVIRONMENT",
    "FileOutcome",
    "FleetReport",
    "cached_machine",
    "estimate_file",
    "estimate_many",
    "resolve_recordings",
]
