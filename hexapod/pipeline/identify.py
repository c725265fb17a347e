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
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from estimation.errors import ConfigError, DataError
from hexapod.io.recording import Recording
from hexapod.model import Hexapod
from hexapod.pipeline.prepass import ACCEL_FAULTS, corrected_accelerations, sensor_faults
from hexapod.pipeline.settings import EstimatorSettings
from kinematics.forward import ForwardSolver

if TYPE_CHECKING:
    from estimation.identification import StrutIdentification

    from hexapod.config import Config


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
                "identification": {f"strut{i + 1}": s.to_dict() for i, s in enumerate(self.struts)}}


def identify_machine(
    hexapod: Hexapod, recording: Recording, settings: EstimatorSettings | None = None, *,
    solver: ForwardSolver | None = None, progress: bool = False,
) -> MachineIdentification:
    """Identify the six struts' models on ``recording``; the settings that run them.

    Parameters
    ----------
    hexapod
        The machine.
    recording
        Encoders and accelerometers of a run that moves the struts (the more
        it excites their modes, the better: a slow, smooth path identifies
        little, and then matters little either).
    settings
        The settings to start from (units, sensors; default ``EstimatorSettings()``);
        their strut models are replaced by the identified ones.
    solver
        FK solver to reuse.
    progress
        Show a progress bar over the struts.

    Raises
    ------
    DataError
        A recording too short, or whose encoders are not this machine's lengths.
    """
    from estimation.identification import identify_strut

    started = time.perf_counter()
    if not isinstance(recording, Recording):
        raise DataError(f"recording: {recording!r}; expected a hexapod.io.Recording")
    settings = EstimatorSettings() if settings is None else settings
    if solver is None:
        solver = ForwardSolver.from_model(hexapod.model, home=hexapod.geometry.home_pose)
    corrected = corrected_accelerations(hexapod, recording, settings, solver)
    if settings.faults is not None:
        # A faulty accelerometer's samples tell nothing of its strut.
        bits = sensor_faults(recording, corrected, settings).offline_bits.T
        corrected = np.where((bits & ACCEL_FAULTS) != 0, np.nan, corrected)
    struts = []
    legs = range(6)
    if progress:
        from tqdm import tqdm

        legs = tqdm(legs, desc="identify", unit="strut", leave=False)
    for i in legs:
        struts.append(identify_strut(recording.t, recording.encoders[:, i], corrected[:, i],
                                     r_encoder=settings.filters[i].r_encoder))
    filters = tuple(s.spec for s in struts)
    source = f"identified on {recording.source}"
    return MachineIdentification(tuple(struts), settings.with_filters(filters, source),
                                 recording.source, time.perf_counter() - started)


def settings_with_model(
    settings: EstimatorSettings, model: MachineIdentification | Config | str | os.PathLike[str],
) -> EstimatorSettings:
    """``settings`` running the strut models of ``model`` (an identification or a model file).

    A model file must hold identified models (``[estimator] model_source``
    other than ``"conservative"``) for this machine's six struts.
    """
    if isinstance(model, MachineIdentification):
        return settings.with_filters(model.settings.filters, model.settings.model_source)
    from hexapod.config import Config, load_config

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


__all__ = ["MachineIdentification", "identify_machine", "settings_with_model"]
