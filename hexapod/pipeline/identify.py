"""Know the machine from its own data: the six struts' models identified from one recording.

Per strut, :func:`estimation.identification.identify_strut` fits the strut
filter's model (structural mode, damping, noise densities, nut-offset
process) to the strut's encoder and accelerometer. What six struts add is the
coupling: each accelerometer also reads the gravity along its strut and the
centripetal term of the platform's motion, which depend on the pose. They are
removed before fitting with the pose and strut rates from the encoders alone
(FK of the raw encoder lengths, rates by central differences), the estimate
available before any model is known; their error (the structural deflection
the encoder misses, ~10 µm of strut length) changes the gravity term by
``g·δ/L ≈ 1e-4 m/s²``, below the accelerometer's noise.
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
from hexapod.pipeline.settings import EstimatorSettings
from hexapod.pipeline.units import accelerations_si
from kinematics.forward import ForwardSolver
from kinematics.strut_motion import coupling_from_lengths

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


def coupling_from_encoders(hexapod: Hexapod, recording: Recording, solver: ForwardSolver
                           ) -> np.ndarray:
    """``(N, 6)`` gravity and centripetal part of each axial reading [m/s²], from the encoders.

    FK of the raw encoder lengths gives the pose; their central differences
    the strut rates. Rows where FK fails take the nearest good row's value.
    """
    g = hexapod.geometry
    fk = solver.solve_batch(recording.encoders, guess=g.home_pose)
    if not fk.ok.any():
        raise DataError(f"{recording.source}: forward kinematics of the encoder lengths fails "
                        "on every row; expected lengths of this machine in m")
    good = np.flatnonzero(fk.ok)
    nearest = good[np.clip(np.searchsorted(good, np.arange(len(recording))), 0, good.size - 1)]
    poses = fk.poses[nearest]
    rates = np.gradient(recording.encoders, recording.t, axis=0)
    return coupling_from_lengths(g.base_anchors, g.platform_anchors, poses, rates)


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
    accel_range = np.array([s.range_m_s2 - 1.5 * s.lsb_m_s2 for s in settings.accelerometers])
    acc, saturated = accelerations_si(settings, accel_range, recording.accels,
                                      recording.temperatures)
    corrected = acc - coupling_from_encoders(hexapod, recording, solver)
    corrected = np.where(saturated, np.nan, corrected)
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


__all__ = ["MachineIdentification", "coupling_from_encoders", "identify_machine",
           "settings_with_model"]
