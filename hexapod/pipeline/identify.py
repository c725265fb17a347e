"""Know the machine from its own data: the six struts' models identified from one recording.

Per strut, :func:`estimation.identification.identify_strut` fits the strut
filter's model (structural mode, damping, noise densities, nut-offset
process) to the strut's encoder and accelerometer. What six struts add is the
coupling: each accelerometer also reads the gravity along its strut and the
centripetal term of the platform's motion, which depend on the pose. They are
removed before fitting with the pose from the encoders alone
(:func:`hexapod.pipeline.prepass.corrected_accelerations`).
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from threadpoolctl import threadpool_limits

from estimation.errors import ConfigError, DataError
from estimation.filters.models import StrutModelSpec
from hexapod.config import Config, load_config
from hexapod.io.recording import Recording
from hexapod.model import Hexapod
from hexapod.pipeline.prepass import Prepass, prepass
from hexapod.pipeline.settings import EstimatorSettings
from kinematics.forward import ForwardSolver

#: Shortest stretch of usable samples a strut is identified on [s].
MIN_IDENTIFICATION_S = 2.0

#: Longest stretch identified on [s]: a longer recording is identified on its
#: most excited window of this length (the fit's cost grows with the samples,
#: 0.6 s per second of recording; a minute holds thousands of periods of any mode).
MAX_IDENTIFICATION_S = 60.0


def excited_window(recording: Recording, seconds: float) -> slice:
    """The ``seconds``-long window of ``recording`` whose struts accelerate most, from a rest.

    It starts where all six struts stand still for 0.2 s (identification
    takes the accelerometers' bias and noise from that first rest), and among
    such windows it holds the most energy of the encoders' second differences,
    summed over the struts: where the motion excites the modes most. Without
    such a rest, the first ``seconds``.
    """
    from estimation.correction.rests import detect_rests, rest_intervals

    n = len(recording)
    width = round(seconds / recording.dt)
    if width >= n:
        return slice(0, n)
    t = recording.t[0] + np.arange(n) * recording.dt
    rest = np.ones(n, dtype=bool)
    for i in range(6):
        rest &= detect_rests(t, recording.encoders[:, i]).mask
    starts = np.array([a for a, b in rest_intervals(rest) if (b - a) * recording.dt >= 0.2],
                      dtype=np.int64)
    starts = starts[starts + width <= n]
    if starts.size == 0:
        return slice(0, width)
    d2 = np.diff(recording.encoders, n=2, axis=0)
    energy = np.concatenate([[0.0], np.cumsum(np.sum(d2 * d2, axis=1))])
    start = int(starts[np.argmax(energy[starts + width - 2] - energy[starts])])
    return slice(start, start + width)


if TYPE_CHECKING:
    from estimation.identification import StrutIdentification


@dataclass(frozen=True, eq=False)
class MachineIdentification:
    """The six struts' identified models and the settings that run them.

    Attributes
    ----------
    struts
        Six :class:`~estimation.identification.StrutIdentification`, leg 1..6.
    settings
        The estimator settings with the identified strut models.
    source
        The recording identified on.
    seconds
        Wall time of the identification [s].
    """

    struts: tuple[StrutIdentification, ...]
    settings: EstimatorSettings
    source: str
    seconds: float = float("nan")

    def table(self) -> str:
        """A short text table of what was identified, one row per strut."""
        from estimation.identification import format_identification

        return format_identification(self.struts, names=[f"strut {i + 1}" for i in range(6)])

    def model_tables(self) -> dict[str, Any]:
        """The ``[estimator]`` and ``[identification]`` tables of a model file."""
        return {"estimator": self.settings.to_table(),
                "identification": {f"strut{i + 1}": s.to_dict(include_frf=False)
                                   for i, s in enumerate(self.struts)}}


def identify_machine(
    hexapod: Hexapod, recording: Recording, settings: EstimatorSettings | None = None, *,
    solver: ForwardSolver | None = None, progress: bool = False, before: Prepass | None = None,
) -> MachineIdentification:
    """Identify the six struts' models on ``recording``; the settings that run them.

    Parameters
    ----------
    hexapod
        The machine.
    recording
        Encoders and accelerometers of a run that moves the struts (the more
        it excites their modes, the better: a slow, smooth path identifies
        little, and then matters little either). Of a recording longer than
        :data:`MAX_IDENTIFICATION_S`, its most excited window of that length
        (:func:`excited_window`).
    settings
        The settings to start from (units, sensors; default ``EstimatorSettings()``);
        their strut models are replaced by the identified ones.
    solver
        FK solver to reuse.
    progress
        Show a progress bar over the struts.
    before
        The recording's pre-pass (:func:`hexapod.pipeline.prepass.prepass`), if the
        caller has it already; computed here otherwise.

    Raises
    ------
    DataError
        A recording too short, or whose encoders are not this machine's lengths.
    """
    started = time.perf_counter()
    if not isinstance(hexapod, Hexapod):
        raise ConfigError(f"hexapod: {hexapod!r}; expected a hexapod.Hexapod "
                          "(Hexapod.default(), Hexapod.from_urdf(path))")
    if not isinstance(recording, Recording):
        raise DataError(f"recording: {recording!r}; expected a hexapod.io.Recording")
    settings = EstimatorSettings() if settings is None else settings
    if solver is None:
        solver = ForwardSolver.from_model(hexapod.model, home=hexapod.geometry.home_pose)
    if before is None:
        before = prepass(hexapod, recording, settings, solver)
    # A faulty accelerometer's samples tell nothing of its strut.
    corrected = before.usable
    window = excited_window(recording, MAX_IDENTIFICATION_S)
    if window.stop - window.start < len(recording):
        t_start = float(recording.t[window.start])
        recording = replace(recording.slice(window.start, window.stop),
                            source=f"{recording.source} (its most excited {MAX_IDENTIFICATION_S:g} "
                                   f"s, from t = {t_start:.3f} s)")
        corrected = corrected[window]
    # The fit counts in samples: the nominal time base (jitter of a few per cent
    # moves the encoder-derived acceleration by as much, inside the fit's noise).
    t = recording.t[0] + np.arange(len(recording)) * recording.dt
    struts = []
    legs = range(6)
    if progress:
        from tqdm import tqdm

        legs = tqdm(legs, desc="identify", unit="strut", leave=False)
    # Each likelihood is thousands of 10x10 products: a threaded BLAS spends more
    # time waking its threads than computing them (3x slower on two cores).
    with threadpool_limits(limits=1, user_api="blas"):
        for i in legs:
            struts.append(_identify_one(t, recording.encoders[:, i], corrected[:, i],
                                        settings.filters[i], recording.dt,
                                        settings.mode_range_hz[i]))
    filters = tuple(_with_known(s.spec, p) for s, p in zip(struts, settings.filters, strict=True))
    source = f"identified on {recording.source}"
    return MachineIdentification(tuple(struts), settings.with_filters(filters, source),
                                 recording.source, time.perf_counter() - started)


#: Fields of the strut model that the model file gives and identification keeps.
KNOWN_FIELDS: tuple[str, ...] = ("accel_bandwidth_hz", "accel_bandwidth_order", "nut_std_m",
                                 "nut_frequency_hz", "nut_damping")


def _with_known(identified: StrutModelSpec, given: StrutModelSpec) -> StrutModelSpec:
    """``identified`` with the fields the model file knows better than a recording.

    The accelerometer's own response is its data sheet (and the six models
    must have the same states to run as one bank). The nut's offset from the
    motor side (lead error, backlash) is slow and invisible to an
    accelerometer: a recording cannot size it (a fit drives its std to a
    fraction of a µm, and the TCP covariance then claims 100x too much), so
    its size is the screw's, from the model file (``[estimator]``, or what
    ``hexapod compensate`` leaves of it).
    """
    return replace(identified, **{name: getattr(given, name) for name in KNOWN_FIELDS})


def model_metadata(settings: EstimatorSettings,
                   identification: MachineIdentification | None = None) -> dict[str, Any]:
    """The result file's metadata about the struts' models (JSON-safe).

    Where they came from (``model_source``) and, when identified on the
    recording, the ``[estimator]`` and ``[identification]`` tables found.
    """
    from hexapod.io.metadata import json_safe

    extra: dict[str, Any] = {"model_source": settings.model_source}
    if identification is not None:
        extra.update(identification.model_tables())
    return json_safe(extra)


def _identify_one(t: np.ndarray, encoder: np.ndarray, accel: np.ndarray, prior: StrutModelSpec,
                  dt: float, mode_range_hz: tuple[float, float]) -> StrutIdentification:
    """One strut's identification, on the samples its accelerometer may be trusted with.

    Saturated or faulty samples (NaN) end the usable part: the strut is
    identified on what comes before them if that is long enough, and is
    otherwise not identified (the conservative model, and the reason why).
    ``prior`` (the settings' model of the strut) gives what is known, not
    fitted: the accelerometer's own response (the data sheet's bandwidth)
    and the encoder's variance.
    """
    from estimation.identification import identify_strut, unidentified

    bad = np.flatnonzero(~np.isfinite(accel))
    usable = len(t) if bad.size == 0 else int(bad[0])
    reason = "" if bad.size == 0 else (f"accelerometer saturated or faulty from "
                                       f"{t[usable] - t[0]:.3f} s ({bad.size} samples)")
    if usable < round(MIN_IDENTIFICATION_S / dt):
        return unidentified(reason or "recording too short", r_encoder=prior.r_encoder, dt=dt,
                            n_samples=len(t))
    try:
        return identify_strut(t[:usable], encoder[:usable], accel[:usable],
                              r_encoder=prior.r_encoder,
                              accel_bandwidth_hz=prior.accel_bandwidth_hz,
                              accel_bandwidth_order=prior.accel_bandwidth_order, known=prior,
                              mode_range_hz=mode_range_hz)
    except DataError as exc:
        return unidentified(str(exc), r_encoder=prior.r_encoder, dt=dt, n_samples=len(t))


def settings_with_model(
    settings: EstimatorSettings, model: MachineIdentification | Config | str | os.PathLike[str],
) -> EstimatorSettings:
    """``settings`` running the strut models of ``model`` (an identification or a model file).

    A model file must hold identified models (``[estimator] model_source``
    other than ``"conservative"``) for this machine's six struts.
    """
    if isinstance(model, MachineIdentification):
        return settings.with_filters(model.settings.filters, model.settings.model_source)
    if isinstance(model, (str, os.PathLike)):
        model = load_config(Path(model))
    if not isinstance(model, Config):
        raise ConfigError(f"model: {model!r}; expected a MachineIdentification, a model file "
                          "path or a Config")
    given = EstimatorSettings.from_config(model)
    if not given.identified:
        raise ConfigError("model: its [estimator] model_source is 'conservative': no identified "
                          "strut model in it (write one with `hexapod identify REC --out FILE`)")
    return settings.with_filters(given.filters, given.model_source)


__all__ = ["MAX_IDENTIFICATION_S", "MachineIdentification", "excited_window", "identify_machine",
           "model_metadata", "settings_with_model"]
