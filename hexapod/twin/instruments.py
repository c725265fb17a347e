"""Reference instruments of a commissioning run: a laser tracker and a per-strut interferometer.

Each is a frozen spec whose ``measure(truth, rng)`` returns what the
instrument reads, and whose ``noise`` says how uncertain that reading is (the
calibration weights by it). The tracker's standard uncertainty per axis is
``std_m + ppm * 1e-6 * range`` (the usual ``a + b L`` of a tracker's data
sheet, taken as a standard deviation), ``range`` being the distance from the
tracker's station to the target; a 6-DoF probe adds an orientation reading.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from hexapod.errors import ConfigError


def _check(owner: str, **values: float) -> None:
    for name, value in values.items():
        if not (np.isfinite(value) and value >= 0):
            raise ConfigError(f"{owner}.{name}: {value!r}; expected a finite value >= 0")


@dataclass(frozen=True)
class LaserTracker:
    """A laser tracker at ``station_m`` (base frame) measuring TCP positions (and orientations).

    Attributes
    ----------
    std_m : float
        Range-independent standard uncertainty per axis [m].
    ppm : float
        Range-proportional part [1e-6 m/m].
    station_m : tuple of 3 floats
        Tracker position in the base frame [m]; its frame is the base frame.
    orientation_std_rad : float or None
        Per-axis orientation uncertainty of a 6-DoF probe [rad]; None: positions only.
    """

    std_m: float = 5e-6
    ppm: float = 2.0
    station_m: tuple[float, float, float] = (2.0, 0.0, 1.0)
    orientation_std_rad: float | None = None

    def __post_init__(self) -> None:
        _check("LaserTracker", std_m=self.std_m, ppm=self.ppm)
        if self.orientation_std_rad is not None:
            _check("LaserTracker", orientation_std_rad=self.orientation_std_rad)

    @property
    def positions_only(self) -> bool:
        """True without a 6-DoF probe."""
        return self.orientation_std_rad is None

    def position_std(self, tcp_poses: np.ndarray) -> np.ndarray:
        """Per-axis position std ``(N,)`` [m] at TCP poses ``(N, 7)`` or positions ``(N, 3)``."""
        distance = np.linalg.norm(np.asarray(tcp_poses)[:, :3] - np.asarray(self.station_m), axis=1)
        return self.std_m + 1e-6 * self.ppm * distance

    def measure(self, tcp_poses: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Readings of true TCP poses ``(N, 7)``: positions ``(N, 3)`` or XYZQUAT ``(N, 7)``."""
        tcp = np.asarray(tcp_poses, dtype=float)
        position = tcp[:, :3] + self.position_std(tcp)[:, None] * rng.standard_normal((len(tcp), 3))
        if self.positions_only:
            return position
        noise = Rotation.from_rotvec(self.orientation_std_rad * rng.standard_normal((len(tcp), 3)))
        q = (Rotation.from_quat(tcp[:, 3:]) * noise).as_quat()
        q = np.where(q[:, 3:4] < 0, -q, q)
        return np.concatenate([position, q], axis=1)


@dataclass(frozen=True)
class StrutInterferometer:
    """A laser interferometer along each strut: length changes from a datum, ``std_m + ppm`` of travel.

    It counts fringes, so it reads the change of each strut length since the
    first pose, not the absolute length (the paper's Renishaw: ±1.1 ppm).
    """

    std_m: float = 0.1e-6
    ppm: float = 1.1

    def __post_init__(self) -> None:
        _check("StrutInterferometer", std_m=self.std_m, ppm=self.ppm)

    def measure(self, lengths: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Length changes ``(N, 6)`` [m] since the first row of true lengths ``(N, 6)``."""
        L = np.asarray(lengths, dtype=float)
        travel = L - L[0]
        std = self.std_m + 1e-6 * self.ppm * np.abs(travel)
        return travel + std * rng.standard_normal(L.shape)


__all__ = ["LaserTracker", "StrutInterferometer"]
