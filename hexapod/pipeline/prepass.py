"""What a whole recording tells before any filtering: the accelerometers' coupling and their faults.

Both identification and the batch estimate first need each accelerometer
reading without the gravity and centripetal terms of its strut's motion.
Before any model is known the pose comes from the encoders alone (FK of the
raw encoder lengths, strut rates by central differences); its error (the
structural deflection the encoder misses, ~10 µm of strut length) changes the
gravity term by ``g·δ/L ≈ 1e-4 m/s²``, below the accelerometer's noise. On
those readings :func:`estimation.faults.detect_faults` finds the sensor
faults (stuck, flipped, wrong scale, dropouts, noise, encoder jumps) strut by
strut.
"""

from __future__ import annotations

import numpy as np
from scipy.ndimage import median_filter

from estimation.errors import DataError
from estimation.faults import FaultReport, SensorFault, detect_faults
from hexapod.io.recording import Recording
from hexapod.model import Hexapod
from hexapod.pipeline.settings import EstimatorSettings
from hexapod.pipeline.units import accelerations_si
from kinematics.forward import ForwardSolver
from kinematics.strut_motion import coupling_from_lengths

#: Fault bits after which a strut's accelerometer is not used.
ACCEL_FAULTS = int(SensorFault.ACCEL_STUCK | SensorFault.ACCEL_SIGN_FLIP | SensorFault.ACCEL_SCALE
                   | SensorFault.ACCEL_DROPOUT | SensorFault.ACCEL_NOISE)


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
    fk = solver.solve_batch(encoders, guess=g.home_pose)
    if not fk.ok.any():
        raise DataError(f"{recording.source}: forward kinematics of the encoder lengths fails "
                        "on every row; expected lengths of this machine in m")
    good = np.flatnonzero(fk.ok)
    nearest = good[np.clip(np.searchsorted(good, np.arange(len(recording))), 0, good.size - 1)]
    rates = np.gradient(encoders, recording.t, axis=0)
    return coupling_from_lengths(g.base_anchors, g.platform_anchors, fk.poses[nearest], rates)


def corrected_accelerations(hexapod: Hexapod, recording: Recording, settings: EstimatorSettings,
                            solver: ForwardSolver) -> np.ndarray:
    """``(N, 6)`` readings in m/s² without their coupling, NaN where saturated."""
    accel_range = np.array([s.range_m_s2 - 1.5 * s.lsb_m_s2 for s in settings.accelerometers])
    acc, saturated = accelerations_si(settings, accel_range, recording.accels,
                                      recording.temperatures)
    corrected = acc - coupling_from_encoders(hexapod, recording, solver)
    return np.where(saturated, np.nan, corrected)


def sensor_faults(recording: Recording, corrected: np.ndarray, settings: EstimatorSettings
                  ) -> FaultReport:
    """The six struts' sensor faults in ``recording`` (``corrected`` from :func:`corrected_accelerations`).

    The detectors count in samples, so they run on the recording's nominal
    time base (its median step): timestamp jitter of a few per cent moves the
    derivative they compare by as much, far inside their tolerances.
    """
    t = recording.t[0] + np.arange(len(recording)) * recording.dt
    specs = settings.accelerometers
    encoders = settings.encoders
    if all(s == specs[0] for s in specs) and all(e == encoders[0] for e in encoders):
        return detect_faults(t, recording.encoders.T, corrected.T, accelerometer=specs[0],
                             encoder=encoders[0])
    reports = [detect_faults(t, recording.encoders[:, i], corrected[:, i],
                             accelerometer=specs[i], encoder=encoders[i]) for i in range(6)]
    return FaultReport(bits=np.stack([r.bits for r in reports]),
                       offline_bits=np.stack([r.offline_bits for r in reports]),
                       dt=reports[0].dt)


__all__ = ["ACCEL_FAULTS", "corrected_accelerations", "coupling_from_encoders", "sensor_faults"]
