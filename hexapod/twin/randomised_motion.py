"""Random moves for the randomised twins: slow, gentle, fast and reversing.

The twin the estimator grew up on moves one way: a 300 mm out-and-back run in
1 s on the single bed, a 100 mm/s circle on the machine. These draw moves of
four kinds, each from ranges of its own (seeded by the caller's generator):

- ``slow``: short strokes at a few cm/s (little to see for the accelerometer);
- ``gentle``: long strokes at low acceleration (the mode barely excited);
- ``fast``: long strokes at high speed and acceleration (lead error at
  speed/lead Hz, the accelerometer near its range);
- ``reversing``: back and forth with no rest at the turns (the backlash
  crossed at speed, over and over).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from hexapod.twin.strut_bed import MoveSpec
from hexapod.twin.toolpath import MotionLimits, Trajectory, concatenate, linear_move, make_toolpath

__all__ = ["MOVE_KINDS", "MachineMove", "random_move", "random_toolpath"]

#: The kinds of move, in the order benchmarks cycle through them.
MOVE_KINDS: tuple[str, ...] = ("slow", "gentle", "fast", "reversing")


def _check_kind(kind: str) -> None:
    if kind not in MOVE_KINDS:
        from hexapod.errors import ConfigError

        raise ConfigError(f"move kind: {kind!r}; expected one of {MOVE_KINDS}")


def random_move(rng: np.random.Generator, kind: str) -> MoveSpec:
    """A single-bed move of ``kind`` (strokes [m] and durations [s] drawn uniformly).

    slow: 10–40 mm in 1.5–3 s; gentle: 100–300 mm in 2.5–3.5 s; fast:
    200–300 mm in 0.5–0.8 s (up to 1.1 m/s and 7 m/s²); reversing: 20–100 mm
    in 0.3–0.8 s, 2–4 cycles with no rest at the turns. Every record starts
    with the 1 s rest the bias is learnt on and ends with 0.5–1 s of rest.
    """
    _check_kind(kind)
    stroke, duration = {"slow": ((0.01, 0.04), (1.5, 3.0)),
                        "gentle": ((0.10, 0.30), (2.5, 3.5)),
                        "fast": ((0.20, 0.30), (0.5, 0.8)),
                        "reversing": ((0.02, 0.10), (0.3, 0.8))}[kind]
    move = {"stroke_m": float(rng.uniform(*stroke)),
            "move_duration_s": float(rng.uniform(*duration)),
            "rest_after_s": float(rng.uniform(0.5, 1.0))}
    if kind == "reversing":
        move |= {"rest_between_s": 0.0, "cycles": int(rng.integers(2, 5))}
    return MoveSpec(**move)


@dataclass(frozen=True, eq=False)
class MachineMove:
    """A drawn six-strut toolpath and what was drawn for it.

    Attributes
    ----------
    kind
        One of :data:`MOVE_KINDS`.
    trajectory
        The TCP trajectory at the physics period.
    limits
        Its path limits [m/s, m/s², m/s³, rad/s, ...].
    size_m
        Circle radius or reversal amplitude [m].
    """

    kind: str
    trajectory: Trajectory
    limits: MotionLimits
    size_m: float


def random_toolpath(rng: np.random.Generator, kind: str, T_base_tcp_home: pin.SE3, dt: float,
                    *, scale: float = 1.0) -> MachineMove:
    """A six-strut TCP toolpath of ``kind`` around ``T_base_tcp_home``, sampled every ``dt`` [s].

    Sizes are for the default machine times ``scale`` [-]. slow: a circle of
    10–15 mm at 25–40 mm/s; gentle: a circle of 20–30 mm at 50–100 mm/s and
    0.2–0.5 m/s²; fast: a circle of 20–30 mm at 200–300 mm/s and 2–4 m/s²;
    reversing: three cycles of ±10–25 mm along a random direction with a
    0.5–2° tilt about another, at 100–200 mm/s and 1–3 m/s², turning with no
    rest. Speeds and accelerations scale with ``scale`` too.
    """
    _check_kind(kind)
    u = rng.uniform
    if kind == "reversing":
        limits = MotionLimits(feed=scale * u(0.1, 0.2), accel=scale * u(1.0, 3.0),
                              jerk=scale * u(20.0, 60.0))
        size = scale * u(0.010, 0.025)
        direction, axis = (v / np.linalg.norm(v) for v in rng.standard_normal((2, 3)))
        tilt = math.radians(u(0.5, 2.0))
        stops = [T_base_tcp_home * pin.SE3(pin.exp3(sign * tilt * axis), sign * size * direction)
                 for sign in (1.0, -1.0)]
        # Turning points a few samples long (two a side: a one-sample part would
        # lose its period in concatenate): the struts reverse under the servo's lag.
        legs = [linear_move(T_base_tcp_home, stops[0], limits, dt=dt, dwell=0.5)]
        for k in range(5):
            legs.append(linear_move(stops[k % 2], stops[(k + 1) % 2], limits, dt=dt,
                                    dwell=2 * dt))
        legs.append(linear_move(stops[1], T_base_tcp_home, limits, dt=dt, dwell=0.5))
        return MachineMove(kind, concatenate(*legs), limits, size)
    radius, feed, accel, jerk = {"slow": ((0.010, 0.015), (0.025, 0.04), (0.2, 0.5), (5.0, 10.0)),
                                 "gentle": ((0.020, 0.030), (0.05, 0.10), (0.2, 0.5), (2.0, 5.0)),
                                 "fast": ((0.020, 0.030), (0.20, 0.30), (2.0, 4.0),
                                          (50.0, 100.0))}[kind]
    size = scale * u(*radius)
    limits = MotionLimits(feed=scale * u(*feed), accel=scale * u(*accel), jerk=scale * u(*jerk))
    path = make_toolpath("circle", T_base_tcp_home, limits=limits, dt=dt, radius=size)
    return MachineMove(kind, path, limits, size)
