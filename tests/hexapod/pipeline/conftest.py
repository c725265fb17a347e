"""Fixtures of the pipeline tests: one FK solver, one short twin run and its 20 laps per session."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from hexapod.io.recording import Recording
from hexapod.model import Hexapod
from hexapod.pipeline import EstimatorSettings
from hexapod.twin.hexapod_twin import TwinRun, simulate_hexapod
from hexapod.twin.randomised import told_settings
from hexapod.twin.toolpath import MotionLimits, concatenate, linear_move
from kinematics.forward import ForwardSolver


@pytest.fixture(scope="session")
def solver(hexapod: Hexapod) -> ForwardSolver:
    """A compiled FK solver of the default machine (built once: it compiles code)."""
    return ForwardSolver.from_model(hexapod.model, home=hexapod.geometry.home_pose)


def short_toolpath(hexapod: Hexapod, dt: float = 1e-4):  # type: ignore[no-untyped-def]
    """Out and back: 30/20/-10 mm with a 0.6° tilt, 0.3 s rests; 2.6 s at 1 kHz (physics step ``dt``)."""
    g = hexapod.geometry
    home = g.T_base_home * g.T_platform_tcp
    goal = home * pin.SE3(pin.exp3(np.array([0.0, 0.01, 0.0])), np.array([0.03, 0.02, -0.01]))
    limits = MotionLimits(feed=0.1, accel=1.5, jerk=30.0)
    return concatenate(linear_move(home, goal, limits, dt=dt, dwell=0.3),
                       linear_move(goal, home, limits, dt=dt, dwell=0.3))


@pytest.fixture(scope="session")
def short_run(hexapod: Hexapod, solver: ForwardSolver) -> TwinRun:
    """The twin along :func:`short_toolpath`, seed 3."""
    return simulate_hexapod(hexapod, short_toolpath(hexapod), seed=3, solver=solver)


@pytest.fixture(scope="session")
def laps_recording(short_run: TwinRun) -> Recording:
    """20 laps of :func:`short_run`'s recording (it starts and ends at rest at home), 52 s at
    1 kHz: long enough for the full filter's covariance to converge and be held."""
    rec = short_run.recording
    laps, n = 20, len(rec)
    return Recording(t=np.arange(laps * n) * rec.dt, encoders=np.tile(rec.encoders, (laps, 1)),
                     accels=np.tile(rec.accels, (laps, 1)), source="laps")


@pytest.fixture(scope="session")
def told() -> EstimatorSettings:
    """Settings told the default twin's true strut modes (what identification should find)."""
    return told_settings()


@pytest.fixture(scope="session")
def toolpath_of():  # type: ignore[no-untyped-def]
    """:func:`short_toolpath`, for tests that build their own machine."""
    return short_toolpath
