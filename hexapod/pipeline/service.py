"""One recording estimated, one way: the path behind ``hexapod estimate``, fleets and notebooks.

:func:`estimate_file` is the whole of it, in order, each step once:

1. read the recording (:func:`hexapod.io.read_recording`: CSV, npz or a DAQ format,
   through the model file's ``[channels]`` and the request's channel map) and convert
   its units of time and length (:func:`convert_units`);
2. the model file's encoder corrections (compensation, offsets), then the unit
   checks of the six struts against the machine (:func:`check_six_strut_units`);
3. the pre-pass (coupling-free accelerations, sensor faults), once;
4. identification of the struts' models, once, when neither the model file nor
   ``--model`` holds them;
5. the causal pass, the smoother, the no-coupling ablation
   (:func:`hexapod.pipeline.evaluation.evaluate`), and the accuracy table where the
   recording has a reference — or, for a causal estimate of a recording without
   one, the pass in chunks written as they come, so a long run is never held;
6. the result file, with the identified model in its metadata.

A :class:`Machine` (the machine, its settings, encoder corrections and one FK
solver) is built once per model file and reused for every recording of a
folder or fleet worker.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from estimation.errors import ConfigError
from hexapod.edge_rules import (
    RECORDING_LENGTH_UNITS,
    TIME_UNITS,
    check_accel_units,
    check_lengths,
    check_time,
    check_time_unit,
)
from hexapod.encoder_corrections import EncoderCorrections
from hexapod.io import ENCODER_COLUMNS, Recording, check_channel_map, read_recording
from hexapod.model import Hexapod
from hexapod.pipeline.accuracy import Accuracy
from hexapod.pipeline.estimator import PoseEstimator
from hexapod.pipeline.evaluation import evaluate
from hexapod.pipeline.identify import MachineIdentification, identify_machine, model_metadata
from hexapod.pipeline.prepass import prepass
from hexapod.pipeline.results import write_trajectory, write_trajectory_chunks
from hexapod.pipeline.settings import EstimatorSettings
from kinematics.forward import ForwardSolver

if TYPE_CHECKING:
    from hexapod.config import Config

#: Recordings longer than this many samples get a progress bar (``progress=None``).
PROGRESS_MIN_SAMPLES = 20_000

#: Rows per piece of a chunked causal estimate (written as they come).
CHUNK_SAMPLES = 65536

Note = Callable[[str], None]


@dataclass(frozen=True)
class EstimateRequest:
    """What to estimate of a recording, and how (the options of ``hexapod estimate``).

    Attributes
    ----------
    smooth
        Write the RTS-smoothed estimate instead of the causal one.
    coupling
        Remove the pose-dependent gravity/centripetal terms (None: the model file's).
    accel_units
        Unit of the accelerometer columns, ``"m/s2"``, ``"g"`` or ``"V"`` (None: the model file's).
    time_units, length_units
        Units of the ``t`` and encoder columns (``"s"``, ``"ms"``, ``"us"``; ``"m"``, ``"mm"``,
        ``"um"``), converted to s and m on reading.
    model
        The machine model file, stating that it holds the struts' identified models
        (``--model``, as ``hexapod identify`` writes it): the same file as ``config``, which it
        replaces; a file without identified models is an error naming ``--config``.
    identify
        Without a model, identify the struts on the recording (False: the conservative model).
    ablation
        With a reference, also estimate without the coupling for the accuracy table.
    progress
        Show progress bars (None: for recordings over :data:`PROGRESS_MIN_SAMPLES` samples).
    channels
        Recording column -> channel name of the file (``--channels``), over the model file's
        ``[channels]``; a mapping, kept as sorted ``(column, channel)`` pairs.
    """

    smooth: bool = False
    coupling: bool | None = None
    accel_units: str | None = None
    time_units: str = "s"
    length_units: str = "m"
    model: str | os.PathLike[str] | None = None
    identify: bool = True
    ablation: bool = False
    progress: bool | None = None
    channels: tuple[tuple[str, str], ...] | Mapping[str, str] = ()

    def __post_init__(self) -> None:
        for name in ("smooth", "identify", "ablation"):
            if not isinstance(getattr(self, name), bool):
                raise ConfigError(f"{name}: {getattr(self, name)!r}; expected True or False")
        # Pairs, not a dict: the request stays hashable and pickles to a fleet's workers.
        pairs = dict(self.channels)
        object.__setattr__(self, "channels",
                           tuple(sorted(check_channel_map(pairs, "--channels").items())))
        for name, allowed in (("time_units", TIME_UNITS), ("length_units", RECORDING_LENGTH_UNITS)):
            if getattr(self, name) not in allowed:
                raise ConfigError(f"{name}: {getattr(self, name)!r}; expected one of "
                                  f"{tuple(allowed)}")

    def key(self, settings: EstimatorSettings) -> str:
        """The name of the estimate written (a row of the accuracy table) when run on ``settings``."""
        key = "fused, smoothed" if self.smooth else "fused, causal"
        return key + ("" if settings.coupling else ", no coupling")


@dataclass(frozen=True, eq=False)
class Machine:
    """A machine as a model file describes it, ready to estimate: built once, used for many files.

    Attributes
    ----------
    hexapod
        The machine (geometry, Pinocchio model).
    settings
        The estimator's settings: the model file's, with the request's coupling, units and
        ``model`` applied.
    corrections
        The model file's encoder corrections, applied to each recording at the edge.
    solver
        The machine's FK solver, shared by the pre-pass, identification and every pass.
    channels
        The model file's ``[channels]`` with the request's map over it: the file's channel
        of each recording column.
    """

    hexapod: Hexapod
    settings: EstimatorSettings
    corrections: EncoderCorrections
    solver: ForwardSolver
    channels: Mapping[str, str] = field(default_factory=dict)

    @classmethod
    def load(cls, config: Config | str | os.PathLike[str] | None = None,
             request: EstimateRequest = EstimateRequest(), *, hexapod: Hexapod | None = None,
             solver: ForwardSolver | None = None) -> Machine:
        """The machine of the model file ``config`` (default: the shipped one) for ``request``.

        ``hexapod`` and ``solver``, when given, must be the file's machine (a fleet worker's
        cache); otherwise they are built here.
        """
        from hexapod.config import Config, load_config

        config = model_file_of(config, request.model)
        config = config if isinstance(config, Config) else load_config(config)
        hexapod = Hexapod.from_geometry(config.geometry) if hexapod is None else hexapod
        if solver is None:
            solver = ForwardSolver.from_model(hexapod.model, home=hexapod.geometry.home_pose)
        settings = EstimatorSettings.from_config(config)
        changes: dict[str, object] = {}
        if request.coupling is not None:
            changes["coupling"] = request.coupling
        if request.accel_units is not None:
            changes["accel_units"] = request.accel_units
        settings = settings.with_changes(**changes) if changes else settings
        _check_identified(request, settings)
        channels = {**config.channels, **dict(request.channels)}
        return cls(hexapod, settings, EncoderCorrections.from_config(config), solver, channels)


def _check_identified(request: EstimateRequest, settings: EstimatorSettings) -> None:
    if request.model is not None and not settings.identified:
        raise ConfigError(f"--model {request.model}: its [estimator] model_source is "
                          "'conservative': no identified strut model in it (write one with "
                          "`hexapod identify REC --out FILE`, or give a file without them as "
                          "--config)")


def model_file_of(config: Config | str | os.PathLike[str] | None,
                  model: str | os.PathLike[str] | None) -> Config | str | os.PathLike[str] | None:
    """The one machine model file of ``--config`` and ``--model``: the whole machine (geometry,
    sensors, encoder corrections, calibration, strut models) comes from it, so two different
    files are an error rather than a mix of both."""
    if model is None:
        return config
    if config is not None and (not isinstance(config, (str, os.PathLike))
                               or Path(config).resolve() != Path(model).resolve()):
        raise ConfigError(f"--model {model} and --config {config}: two model files; expected one "
                          "(a model file is the whole machine: `hexapod identify --config "
                          f"{config} --out FILE` writes one that holds both)")
    return model


def check_request(config: str | os.PathLike[str] | None, request: EstimateRequest) -> None:
    """Raise the error :meth:`Machine.load` would, without building the machine (cheap)."""
    from hexapod.config import load_config

    settings = EstimatorSettings.from_config(load_config(model_file_of(config, request.model)))
    if request.accel_units is not None:
        settings = settings.with_changes(accel_units=request.accel_units)
    _check_identified(request, settings)


@dataclass(frozen=True, eq=False)
class EstimateOutcome:
    """What :func:`estimate_file` wrote and found.

    Attributes
    ----------
    path
        The result file written.
    rows, key
        Poses written and which estimate (``"fused, causal"``, ...).
    flag_counts, flagged
        Rows per flag name and rows with any flag.
    identification
        The struts' models identified on the recording (None: the model file's were used).
    table
        Row name -> :class:`Accuracy` (empty without a reference).
    """

    path: Path
    rows: int
    key: str
    flag_counts: dict[str, int]
    flagged: int
    identification: MachineIdentification | None = None
    table: dict[str, Accuracy] = field(default_factory=dict)

    def summary(self) -> dict[str, Any]:
        """Plain values for a fleet's report: ``samples``, ``flagged``."""
        return {"samples": self.rows, "flagged": self.flagged}


def convert_units(recording: Recording, *, time_units: str = "s", length_units: str = "m",
                  settings: EstimatorSettings | None = None) -> Recording:
    """``recording`` with ``t`` and the encoders converted to s and m (unchanged if already);
    its notes worded again by the time rules of ``settings`` (default: the shipped ones).

    Columns whose file stated their unit (:attr:`Recording.stated_units`) were converted on
    reading: the option must then be left at s/m or name the same unit, else a ConfigError.
    """
    from hexapod.edge_rules import LENGTH_UNITS, unit_name

    stated = recording.stated_units
    for option, value, columns in (("--time-units", time_units, ("t",)),
                                   ("--length-units", length_units, ENCODER_COLUMNS)):
        column = next((c for c in columns if c in stated), None)
        if column is None:
            continue
        if value not in ("s", "m", unit_name(stated[column])):
            raise ConfigError(f"{option} {value}: {recording.source} states {column} in "
                              f"{stated[column]!r} (converted on reading); expected {option} "
                              f"left out")
    time_units = "s" if "t" in stated else time_units
    length_units = "m" if "enc1" in stated else length_units
    if time_units == "s" and length_units == "m":
        return recording
    t = recording.t * TIME_UNITS[time_units]
    # The gap notes were worded in the file's unit; say them again in seconds (the
    # steps' ratios to the median, hence their kinds, do not change).
    rules = None if settings is None else settings.time_rules
    notes = check_time(t, recording.source, rules=rules).notes(recording.source)
    return Recording(t=t, encoders=recording.encoders * LENGTH_UNITS[length_units],
                     accels=recording.accels, temperatures=recording.temperatures,
                     reference=recording.reference, source=recording.source, notes=notes,
                     stated_units=recording.stated_units)


def check_six_strut_units(recording: Recording, machine: Machine) -> None:
    """Unit sanity of a six-strut recording for ``machine`` (:mod:`hexapod.edge_rules.units`):
    the time unit by the sample rate, lengths by the stroke, accelerometers by gravity at rest."""
    g, settings = machine.hexapod.geometry, machine.settings
    check_time_unit(recording.t, source=recording.source)
    check_lengths(recording.encoders, (g.length_min, g.length_max), source=recording.source)
    check_accel_units(recording.t, recording.accels, g, accel_units=settings.accel_units,
                      accelerometers=settings.accelerometers, warmup_s=settings.warmup_s,
                      source=recording.source)


def prepare(recording: Recording | str | os.PathLike[str], machine: Machine,
            request: EstimateRequest = EstimateRequest(), *, note: Note | None = None
            ) -> Recording:
    """Steps 1-2: the recording read (if a path), in s and m, its encoders corrected, checked.

    ``note`` receives each line worth knowing (gaps, the corrections applied).
    """
    if not isinstance(recording, Recording):
        # Read by the time rules the estimator will run with: a file it accepts is read.
        recording = read_recording(recording, rules=machine.settings.time_rules,
                                   channels=machine.channels,
                                   accel_units=machine.settings.accel_units)
    recording = convert_units(recording, time_units=request.time_units,
                              length_units=request.length_units, settings=machine.settings)
    if machine.corrections.active:
        recording = machine.corrections.apply(recording)
        if note is not None:
            note(f"encoders corrected by the model file: {machine.corrections.describe()}")
    check_six_strut_units(recording, machine)
    if note is not None:
        for line in recording.notes:
            note(line)
    return recording


def estimate_file(recording: Recording | str | os.PathLike[str], out: str | os.PathLike[str],
                  machine: Machine, request: EstimateRequest = EstimateRequest(), *,
                  command: str | None = None, note: Note | None = None,
                  on_identified: Callable[[MachineIdentification], None] | None = None,
                  ) -> EstimateOutcome:
    """Estimate ``recording`` (a path or a :class:`Recording`) on ``machine`` and write ``out``.

    The steps of the module docstring. ``command`` goes into the result's metadata;
    ``on_identified`` is called with the identification as soon as it is known (before
    the long pass), e.g. to print it.
    """
    recording = prepare(recording, machine, request, note=note)
    progress = (len(recording) > PROGRESS_MIN_SAMPLES if request.progress is None
                else request.progress)
    settings = machine.settings
    identify = request.identify and not settings.identified
    before = None
    if identify or settings.faults is not None:
        before = prepass(machine.hexapod, recording, settings, machine.solver)
    identification = None
    if identify:
        identification = identify_machine(machine.hexapod, recording, settings,
                                          solver=machine.solver, progress=progress, before=before)
        settings = identification.settings
        if on_identified is not None:
            on_identified(identification)
    extra = model_metadata(settings, identification)
    key = request.key(settings)
    if recording.reference is None and not request.smooth:
        estimator = PoseEstimator(hexapod=machine.hexapod, settings=settings,
                                  solver=machine.solver, corrections=EncoderCorrections.none())
        chunks = estimator.run_chunks(recording, CHUNK_SAMPLES, progress=progress,
                                      identify=False, before=before)
        written = write_trajectory_chunks(out, chunks, command, extra=extra)
        return EstimateOutcome(written.path, written.rows, key, written.flag_counts,
                               written.flagged, identification)
    evaluation = evaluate(machine.hexapod, recording, settings, solver=machine.solver,
                          smooth=request.smooth,
                          ablation=recording.reference is not None and request.ablation,
                          progress=progress, identify=False, before=before)
    trajectory = evaluation.trajectories[key]
    path = write_trajectory(out, trajectory, command, extra=extra)
    return EstimateOutcome(path, len(trajectory), key, trajectory.flag_counts(),
                           int((trajectory.flags != 0).sum()), identification,
                           dict(evaluation.table))


def write_outcome_lines(outcome: EstimateOutcome) -> list[str]:
    """The lines ``hexapod estimate`` prints about what it wrote."""
    lines = [f"wrote {outcome.path}: {outcome.rows} poses ({outcome.key}); "
             f"{outcome.flagged} sample(s) flagged"]
    if outcome.flagged:
        lines.append("flags: " + ", ".join(f"{name} {n}"
                                           for name, n in outcome.flag_counts.items()))
    return lines


__all__ = [
    "CHUNK_SAMPLES",
    "PROGRESS_MIN_SAMPLES",
    "EstimateOutcome",
    "EstimateRequest",
    "Machine",
    "check_request",
    "check_six_strut_units",
    "convert_units",
    "estimate_file",
    "model_file_of",
    "prepare",
    "write_outcome_lines",
]
