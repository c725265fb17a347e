"""What a whole recording tells before any filtering: the accelerometers' coupling and their faults.

Both identification and the batch estimate first need each accelerometer
reading without the gravity and centripetal terms of its strut's motion.
Before any model is known the pose comes from the encoders alone (FK of the
raw encoder lengths, strut rates by central differences); its error (the
structural deflection the encoder misses, ~10 µm of strut length) changes the
gravity term by ``g·δ/L ≈ 1e-4 m/s²``, below the accelerometer's noise. On
those readings :func:`estimation.faults.detect_faults` finds the sensor
faults (stuck, flipped, wrong scale, dropouts, noise, delay; the encoder's jumps,
slips, stuck or noisy readings and lag) strut by strut.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.ndimage import median_filter

from estimation.errors import DataError
from estimation.faults import FaultReport, detect_faults
from estimation.faults.spec import ACCEL_FAULTS as SENSOR_ACCEL_FAULTS
from hexapod.edge_rules.units import accelerations_si, saturation_limits
from hexapod.io.recording import Recording
from hexapod.model import Hexapod
from hexapod.pipeline.settings import EstimatorSettings
from kinematics.forward import ForwardSolver
from kinematics.strut_motion import coupling_from_lengths

#: Rows of the pre-pass's kinematics computed at once (bounds its memory on long recordings).
PREPASS_BLOCK = 65536

#: Fault bits after which a strut's accelerometer is not used.
ACCEL_FAULTS = int(SENSOR_ACCEL_FAULTS)


def coupling_from_encoders(hexapod: Hexapod, recording: Recording, solver: ForwardSolver
                           ) -> np.ndarray:
    """``(N, 6)`` gravity and centripetal part of each axial reading [m/s²], from the encoders.

    The encoders are first median-filtered over 5 samples: one glitched count
    (a 1 mm spike) would otherwise jump the pose and, differentiated, make a
    1 m/s strut rate whose centripetal term shows on every accelerometer,
    while the real coupling changes over tens of milliseconds. Rows where FK
    fails take the nearest good row's pose.
    """
    g = hexapod.geometry
    encoders = median_filter(recording.encoders, size=(5, 1), mode="nearest")
    rates = np.gradient(encoders, recording.t, axis=0)
    n = len(recording)
    out = np.full((n, 6), np.nan)
    start = g.home_pose
    # In blocks: the pose, J⁻¹ and the strut kinematics of an hour's rows would be GBs.
    for a in range(0, n, PREPASS_BLOCK):
        b = min(n, a + PREPASS_BLOCK)
        poses, J_inv, ok = solver.track(encoders[a:b], start)
        good = np.flatnonzero(ok)
        if good.size:
            start = poses[good[-1]]
            rows = _nearest_after(good, b - a)
            out[a:b] = coupling_from_lengths(g.base_anchors, g.platform_anchors, poses[rows],
                                             rates[a:b], J_pose_lengths=J_inv[rows])
    solved = np.flatnonzero(~np.isnan(out[:, 0]))
    if not solved.size:
        raise DataError(f"{recording.source}: forward kinematics of the encoder lengths fails "
                        "on every row; expected lengths of this machine in m")
    # Rows of a block with no pose take the coupling of the next row that has one.
    return out[_nearest_after(solved, n)]


def _nearest_after(good: np.ndarray, n: int) -> np.ndarray:
    """For each of ``n`` rows, the first of the sorted rows ``good`` at or after it (the last after them)."""
    return good[np.clip(np.searchsorted(good, np.arange(n)), 0, good.size - 1)]


def corrected_accelerations(hexapod: Hexapod, recording: Recording, settings: EstimatorSettings,
                            solver: ForwardSolver) -> np.ndarray:
    """``(N, 6)`` readings in m/s² without their coupling, NaN where saturated."""
    acc, saturated = accelerations_si(settings, saturation_limits(settings), recording.accels,
                                      recording.temperatures)
    corrected = acc - coupling_from_encoders(hexapod, recording, solver)
    return np.where(saturated, np.nan, corrected)


def sensor_faults(recording: Recording, corrected: np.ndarray, settings: EstimatorSettings
                  ) -> FaultReport:
    """The six struts' sensor faults in ``recording`` (``corrected`` from :func:`corrected_accelerations`).

    The detectors count in samples, so they run on the recording's nominal
    time base (its median step): timestamp jitter of a few per cent moves the
    derivative they compare by as much, far inside their tolerances; the
    encoder's slip and noise tests, which see single counts, are told the
    samples' real times.
    """
    t = recording.t[0] + np.arange(len(recording)) * recording.dt
    specs = settings.accelerometers
    encoders = settings.encoders
    # The six at once where their specs agree, unless that costs GBs of temporaries
    # (the detectors keep a dozen arrays of the recording's size).
    if all(s == specs[0] for s in specs) and all(e == encoders[0] for e in encoders) \
            and len(recording) <= PREPASS_BLOCK * 8:
        return detect_faults(t, recording.encoders.T, corrected.T, accelerometer=specs[0],
                             encoder=encoders[0], timestamps=recording.t)
    reports = [detect_faults(t, recording.encoders[:, i], corrected[:, i],
                             accelerometer=specs[i], encoder=encoders[i],
                             timestamps=recording.t) for i in range(6)]
    return FaultReport(bits=np.stack([r.bits for r in reports]),
                       offline_bits=np.stack([r.offline_bits for r in reports]),
                       dt=reports[0].dt)


@dataclass(frozen=True, eq=False)
class Prepass:
    """What a recording tells before any filtering, computed once per recording.

    Attributes
    ----------
    corrected
        ``(N, 6)`` accelerometer readings in m/s² without their coupling, NaN
        where saturated (:func:`corrected_accelerations`).
    faults
        The sensor faults (:func:`sensor_faults`), or None when the settings
        switch fault detection off.
    """

    corrected: np.ndarray
    faults: FaultReport | None

    @property
    def usable(self) -> np.ndarray:
        """``corrected`` with NaN where an accelerometer fault was found (offline bits)."""
        if self.faults is None:
            return self.corrected
        bits = self.faults.offline_bits.T
        return np.where((bits & ACCEL_FAULTS) != 0, np.nan, self.corrected)


def prepass(hexapod: Hexapod, recording: Recording, settings: EstimatorSettings,
            solver: ForwardSolver) -> Prepass:
    """The coupling-free accelerations of ``recording`` and, if the settings ask, its sensor faults.

    They depend on the sensors and the fault detectors of ``settings``, not
    on its strut models: identification and the estimate share one pre-pass.
    """
    corrected = corrected_accelerations(hexapod, recording, settings, solver)
    faults = None if settings.faults is None else sensor_faults(recording, corrected, settings)
    return Prepass(corrected, faults)


__all__ = ["ACCEL_FAULTS", "Prepass", "corrected_accelerations", "coupling_from_encoders",
           "prepass", "sensor_faults"]
