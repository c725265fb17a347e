"""Digital twin of the paper's single-strut test bed.

Signal path, simulated at ``oversample × sample_rate_hz`` and sampled at
``sample_rate_hz``::

    command (minimum-jerk, out and back, rests) -> servo loop -> motor shaft
      -> encoder (quantised motor-side position)
      -> ball screw: lead error, backlash (a play of width ``backlash_m``) -> nut
      -> structural mode (``mode_frequency_hz``, ``mode_damping``) -> strut end
      -> accelerometer (strut-end specific force) and laser interferometer
    plus thermal growth of the strut and the sensor temperature drift, and
    optionally a vibrating floor (:mod:`hexapod.twin.floor`).

The laser, like the paper's, measures displacement from where it was zeroed
(the first sample), so constant offsets between the sensors do not count.
The defaults are set so that the encoder-alone error against the laser is
close to the paper's 34.55 µm std over a 300 mm out-and-back move; the
paper does not give its bed's mode, backlash or screw, so those are
assumptions (see ``StrutBedSpec``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm

from estimation.sensors.accelerometer import simulate_accelerometer
from estimation.sensors.encoder import lead_error, simulate_encoder
from hexapod.strut_bed_spec import MoveSpec, StrutBedSpec
from hexapod.twin.floor import floor_acceleration, mode_response_to_floor
from hexapod.twin.profiles import point_to_point

__all__ = [
    "MoveSpec",
    "StrutBedRun",
    "StrutBedSpec",
    "backlash",
    "drive_strut",
    "drive_struts",
    "move_command",
    "second_order_response",
    "simulate_strut_bed",
]

# MoveSpec and StrutBedSpec, the bed's description, live in hexapod.strut_bed_spec (the model
# file's loader reads them without importing the twin); they are re-exported here.

#: Seed-sequence key of the floor vibration's own random stream.
FLOOR_STREAM = 0xF1002



def move_command(move: MoveSpec, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Commanded position, velocity, acceleration ``(N,)`` [m, m/s, m/s²] at times ``t``."""
    period = 2 * (move.move_duration_s + move.rest_between_s)
    x, v, a = (np.zeros_like(t) for _ in range(3))
    for k in range(move.cycles):
        t_out = move.rest_before_s + k * period
        t_back = t_out + move.move_duration_s + move.rest_between_s
        out = point_to_point(t, 0.0, move.stroke_m, t_out, move.move_duration_s)
        back = point_to_point(t, 0.0, -move.stroke_m, t_back, move.move_duration_s)
        if move.cycles == 1:  # the single run's sums as they always were, to the bit
            return out[0] + back[0], out[1] + back[1], out[2] + back[2]
        x, v, a = x + out[0] + back[0], v + out[1] + back[1], a + out[2] + back[2]
    return x, v, a




@dataclass(frozen=True)
class StrutBedRun:
    """One simulated run, all arrays ``(N,)`` at the DAQ rate.

    Attributes
    ----------
    t
        Sample times [s] from 0.
    command, motor
        Commanded and motor-side position [m].
    nut
        Nut position [m] (motor + lead error, through the backlash).
    strut_end, strut_end_velocity, strut_end_acceleration
        Truth at the accelerometer [m, m/s, m/s²], thermal growth included
        in the position.
    encoder
        Encoder reading [m].
    accel
        Accelerometer output [m/s²] (or V when simulated with ``output="V"``).
    temperature
        Sensor temperature [°C].
    laser
        Interferometer reading [m]: strut-end displacement from ``t = 0``.
    moving
        True where the command moves (the rests are False).
    """

    t: np.ndarray
    command: np.ndarray
    motor: np.ndarray
    nut: np.ndarray
    strut_end: np.ndarray
    strut_end_velocity: np.ndarray
    strut_end_acceleration: np.ndarray
    encoder: np.ndarray
    accel: np.ndarray
    temperature: np.ndarray
    laser: np.ndarray
    moving: np.ndarray


def second_order_response(u: np.ndarray, w: float | np.ndarray, c: float | np.ndarray, dt: float
                          ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Response of ``ÿ = w²(u - y) + c(u̇ - ẏ)`` from rest at ``u[0]``.

    ``u`` is taken piecewise linear between samples (its slope held over
    each step), which is exact for a sampled ramp; holding ``u`` itself
    would delay it by half a step, a lag of ``v·dt/2`` that a fast move
    turns into a false deflection. ``u`` is ``(N,)``, or ``(N, S)`` for ``S``
    independent systems side by side with ``w`` and ``c`` one per column;
    each column's response is the one it would have alone, to the bit.

    Returns
    -------
    y, ẏ, u̇
        Position, velocity and the input's slope at each sample, shaped as ``u``.
    """
    columns = u.reshape(len(u), -1)
    n, m = columns.shape
    w, c = np.broadcast_to(w, (m,)), np.broadcast_to(c, (m,))
    u_dot = np.empty_like(columns)
    u_dot[:-1] = np.diff(columns, axis=0) / dt
    u_dot[-1] = 0.0
    Ad, Bd = np.empty((m, 3, 3)), np.empty((m, 3))
    for j in range(m):
        wj, cj = float(w[j]), float(c[j])
        A = np.zeros((4, 4))
        A[0, 1] = 1.0
        A[1, :3] = -wj * wj, -cj, wj * wj
        A[1, 3], A[2, 3] = cj, 1.0
        Phi = expm(A * dt)
        Ad[j], Bd[j] = Phi[:3, :3], Phi[:3, 3]
    # z[k, j] is system j's step input [y, ẏ, u] at sample k (a 3×1 column): the next is
    # Ad z + Bd u̇, with its input re-anchored on the sample so rounding never
    # accumulates. One stacked matmul a sample calls the same BLAS matrix-vector
    # product, on the same numbers, as a loop over the systems building each input
    # vector anew: the same bits, without Python work per system.
    z = np.empty((n, m, 3, 1))
    z[0, :, 0, 0], z[0, :, 1, 0], z[0, :, 2, 0] = columns[0], 0.0, columns[0]
    rows = list(z)
    forced = list(u_dot[:, :, None, None] * Bd[None, :, :, None])
    inputs, samples = list(z[:, :, 2, 0]), list(columns)
    product = np.empty((m, 3, 1))
    matmul, add = np.matmul, np.add
    for k in range(n - 1):
        add(matmul(Ad, rows[k], out=product), forced[k], out=rows[k + 1])
        inputs[k + 1][...] = samples[k + 1]
    return (z[:, :, 0, 0].reshape(u.shape), z[:, :, 1, 0].reshape(u.shape),
            u_dot.reshape(u.shape))


def backlash(drive: np.ndarray, width: float) -> np.ndarray:
    """Nut position ``(N,)`` [m] driven through a play of ``width`` [m] by ``drive`` ``(N,)``.

    The nut stays put until the screw takes up the gap; it starts engaged
    for a first outward move, half a gap behind the drive.
    """
    out = np.empty_like(drive)
    half = width / 2
    nut = drive[0] - half
    nuts = []
    for x in drive.tolist():  # Python floats: the same IEEE arithmetic, without numpy scalars
        nut = min(max(nut, x - half), x + half)
        nuts.append(nut)
    out[:] = nuts
    return out


def drive_struts(
    specs: Sequence[StrutBedSpec], commands: np.ndarray, dt: float,
    floor: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The drive chains of struts ``specs`` for stroke commands ``(M, S)`` [m] every ``dt`` [s].

    Servo (second order, no feed-forward, so the motor lags the command) →
    ball screw with lead error → backlash → nut → structural mode between nut
    and strut end (base-excited second order). Returns ``(motor, nut, end,
    end_velocity, end_acceleration)``, each ``(M, S)`` in m, m/s, m/s²; column
    ``j`` is strut ``j``'s chain alone (:func:`drive_strut`), to the bit: the
    struts only share the time loop. Used by the single-strut bed and the six-strut twin.

    ``floor`` ``(M, S)`` [m/s²]: the floor's acceleration along each strut
    axis, which shakes the strut end about the nut
    (:func:`hexapod.twin.floor.mode_response_to_floor`); the returned
    acceleration stays the end's relative one (an accelerometer reads it plus
    ``floor``). None: a still floor.
    """
    w_s = np.array([2 * np.pi * spec.servo_bandwidth_hz for spec in specs])
    c_s = np.array([2 * spec.servo_damping * w for spec, w in zip(specs, w_s, strict=True)])
    motor, _, _ = second_order_response(commands, w_s, c_s, dt)
    nut = np.empty_like(motor)
    for j, spec in enumerate(specs):
        nut[:, j] = backlash(motor[:, j] + lead_error(spec.encoder, motor[:, j]), spec.backlash_m)
    w = np.array([2 * np.pi * spec.mode_frequency_hz for spec in specs])
    c = np.array([2 * spec.mode_damping * wj for spec, wj in zip(specs, w, strict=True)])
    end, end_v, nut_v = second_order_response(nut, w, c, dt)
    if floor is None:
        end_a = w * w * (nut - end) + c * (nut_v - end_v)
        return motor, nut, end, end_v, end_a
    # The system is linear: the floor's deflection adds to the nut-driven one.
    shaken, shaken_v = mode_response_to_floor(floor, w, c, dt)
    end, end_v = end + shaken, end_v + shaken_v
    end_a = w * w * (nut - end) + c * (nut_v - end_v) - floor
    return motor, nut, end, end_v, end_a


def drive_strut(
    spec: StrutBedSpec, command: np.ndarray, dt: float, floor: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """One strut's :func:`drive_struts` for a stroke command ``(M,)``; each output ``(M,)``."""
    shaken = None if floor is None else floor[:, None]
    return tuple(a[:, 0] for a in drive_struts([spec], command[:, None], dt, shaken))  # type: ignore[return-value]


def simulate_strut_bed(spec: StrutBedSpec, seed: int, *, accel_output: str = "m/s2"
                       ) -> StrutBedRun:
    """Simulate one run of the bed; the same ``seed`` gives the same run.

    Parameters
    ----------
    spec
        The bed.
    seed
        Seed of the run's noise (sensor noise, laser scale error).
    accel_output
        ``"m/s2"`` or ``"V"``, passed to the accelerometer model.
    """
    rng = np.random.default_rng(seed)
    fs_fine = spec.sample_rate_hz * spec.oversample
    n = round(spec.move.total_s * spec.sample_rate_hz)
    t_fine = np.arange(n * spec.oversample) / fs_fine
    dt = 1.0 / fs_fine
    cmd, cmd_v, _ = move_command(spec.move, t_fine)
    floor = None
    if spec.floor_vibration_m_s2 > 0:
        # Its own stream: a still floor leaves every other draw of the seed as it was.
        floor = floor_acceleration(t_fine.size, dt, spec.floor_vibration_m_s2,
                                   spec.floor_vibration_hz,
                                   np.random.default_rng([seed, FLOOR_STREAM]))[:, 0]
    motor, nut, end, end_v, end_a = drive_strut(spec, cmd, dt, floor)
    temperature = spec.temperature_start_c + spec.temperature_rate_k_per_s * t_fine
    growth = spec.thermal_growth_m_per_k * (temperature - temperature[0])
    sensed = end_a if floor is None else end_a + floor  # the accelerometer reads the absolute
    accel_fine = simulate_accelerometer(spec.accelerometer, t_fine, sensed,
                                        temperature_c=temperature, rng=rng, output=accel_output)
    pick = slice(None, None, spec.oversample)
    truth = end[pick] + growth[pick]
    scale = 1.0 + spec.laser_scale_ppm * 1e-6 * rng.uniform(-1.0, 1.0)
    laser = np.round((truth - truth[0]) * scale / spec.laser_resolution_m) * spec.laser_resolution_m
    moving = np.abs(cmd_v[pick]) > 0
    return StrutBedRun(
        t=t_fine[pick], command=cmd[pick], motor=motor[pick], nut=nut[pick], strut_end=truth,
        strut_end_velocity=end_v[pick], strut_end_acceleration=end_a[pick],
        encoder=simulate_encoder(spec.encoder, motor[pick], rng), accel=accel_fine[pick],
        temperature=temperature[pick], laser=laser, moving=moving)
