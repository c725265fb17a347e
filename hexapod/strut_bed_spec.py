"""What the digital twin's single-strut bed is: the ``[twin]`` section of the model file.

The descriptions live apart from the simulator (:mod:`hexapod.twin.strut_bed`)
so that reading a model file (:mod:`hexapod.config`), which checks the
section, does not import the twin.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from estimation.sensors.accelerometer import AccelerometerSpec
from estimation.sensors.encoder import EncoderSpec
from hexapod.errors import ConfigError

__all__ = ["MoveSpec", "StrutBedSpec"]


def _check_positive(owner: str, names: tuple[str, ...], obj: object, *,
                    allow_zero: tuple[str, ...] = ()) -> None:
    for name in names:
        value = getattr(obj, name)
        ok = value >= 0 if name in allow_zero else value > 0
        if not isinstance(value, (int, float)) or not np.isfinite(value) or not ok:
            bound = ">= 0" if name in allow_zero else "> 0"
            raise ConfigError(f"{owner}.{name}: {value!r}; expected a finite number {bound}")


@dataclass(frozen=True)
class MoveSpec:
    """An out-and-back move with rests, like the paper's.

    Attributes
    ----------
    stroke_m
        Travel of each move [m].
    move_duration_s
        Duration of each of the two moves [s].
    rest_before_s, rest_between_s, rest_after_s
        Rests [s]; the first one also serves to estimate the accelerometer bias.
        ``rest_between_s`` also separates one out-and-back cycle from the next;
        zero reverses without a rest.
    cycles
        Number of out-and-back cycles [-] (1: the paper's single run).
    """

    stroke_m: float = 0.3
    move_duration_s: float = 1.0
    rest_before_s: float = 1.0
    rest_between_s: float = 0.5
    rest_after_s: float = 1.0
    cycles: int = 1

    def __post_init__(self) -> None:
        _check_positive("MoveSpec", ("stroke_m", "move_duration_s", "rest_before_s",
                                     "rest_between_s", "rest_after_s"), self,
                        allow_zero=("rest_between_s",))
        if not isinstance(self.cycles, int) or not 1 <= self.cycles <= 100:
            raise ConfigError(f"MoveSpec.cycles: {self.cycles!r}; expected an integer 1..100")

    @property
    def total_s(self) -> float:
        """Length of the whole record [s]."""
        cycle = 2 * self.move_duration_s + self.rest_between_s
        return (self.rest_before_s + cycle + (self.cycles - 1) * (cycle + self.rest_between_s)
                + self.rest_after_s)


@dataclass(frozen=True)
class StrutBedSpec:
    """The bed: servo, screw, structure, thermal behaviour, sensors (SI units).

    Attributes
    ----------
    sample_rate_hz, oversample
        DAQ rate [Hz] and the factor of the finer simulation rate.
    servo_bandwidth_hz, servo_damping
        Position loop of the motor (no feed-forward: it lags the command).
    backlash_m
        Axial play between screw and nut [m] (assumed; unpreloaded nut).
    mode_frequency_hz, mode_damping
        Structural mode between nut and strut end (assumed; chosen so the
        encoder-alone error matches the paper's 34.55 µm).
    thermal_growth_m_per_k
        Strut growth per kelvin (0.6 m of steel: 0.6 × 11.5e-6).
    temperature_start_c, temperature_rate_k_per_s
        Sensor/strut temperature, rising linearly from the motor's heat.
    laser_resolution_m, laser_scale_ppm
        Interferometer resolution and its ± scale uncertainty (1.1 ppm).
    encoder, accelerometer, move
        The sensors (engineer A's models) and the move.
    floor_vibration_m_s2, floor_vibration_hz
        Floor vibration along the strut axis: rms acceleration [m/s²] (0:
        none) in a band around ``floor_vibration_hz`` [Hz]
        (:mod:`hexapod.twin.floor`). It excites the mode and is read by the
        accelerometer; the encoder and the laser stand on the same floor. On
        the single-strut bed only: the six-strut twin's floor is
        :class:`~hexapod.twin.hexapod_twin.HexapodTwinSpec`'s.
    """

    sample_rate_hz: float = 1000.0
    oversample: int = 10
    servo_bandwidth_hz: float = 30.0
    servo_damping: float = 0.9
    backlash_m: float = 8e-6
    mode_frequency_hz: float = 27.0
    mode_damping: float = 0.05
    thermal_growth_m_per_k: float = 0.6 * 11.5e-6
    temperature_start_c: float = 22.5
    temperature_rate_k_per_s: float = 0.02
    laser_resolution_m: float = 1e-9
    laser_scale_ppm: float = 1.1
    encoder: EncoderSpec = field(default_factory=EncoderSpec.paper_bed)
    accelerometer: AccelerometerSpec = field(default_factory=AccelerometerSpec.kistler_8304b2)
    move: MoveSpec = field(default_factory=MoveSpec)
    floor_vibration_m_s2: float = 0.0
    floor_vibration_hz: float = 15.0

    def __post_init__(self) -> None:
        _check_positive("StrutBedSpec", (
            "sample_rate_hz", "servo_bandwidth_hz", "servo_damping", "backlash_m",
            "mode_frequency_hz", "mode_damping", "thermal_growth_m_per_k",
            "temperature_rate_k_per_s", "laser_resolution_m", "laser_scale_ppm",
            "floor_vibration_m_s2", "floor_vibration_hz"), self,
            allow_zero=("backlash_m", "thermal_growth_m_per_k", "temperature_rate_k_per_s",
                        "laser_scale_ppm", "floor_vibration_m_s2"))
        if not isinstance(self.oversample, int) or not 1 <= self.oversample <= 100:
            raise ConfigError(f"StrutBedSpec.oversample: {self.oversample!r}; expected 1..100")
        if self.mode_frequency_hz * 2.5 > self.sample_rate_hz * self.oversample:
            raise ConfigError(f"StrutBedSpec.mode_frequency_hz: {self.mode_frequency_hz!r}; "
                              "expected below 0.4 × the simulation rate")
