"""The twin on a true machine that differs from the nominal one, and the calibration through it."""

from __future__ import annotations

import itertools

import numpy as np
import pinocchio as pin
import pytest

from hexapod.calibration import check_reference
from hexapod.calibration.job import InstrumentNoise, calibrate_machine
from hexapod.calibration.validation import true_parameters
from hexapod.model import Hexapod
from hexapod.twin.hexapod_twin import simulate_hexapod
from hexapod.twin.instruments import LaserTracker
from hexapod.twin.toolpath import MotionLimits, concatenate, linear_move
from hexapod.twin.true_machine import random_true_machine
from hexapod.workspace import DEFAULT_WORKSPACE
from kinematics import ModelAnchors, strut_lengths
from kinematics.forward import ForwardSolver

#: Stops of the commissioning path: 12 full poses give 72 equations for 42 parameters.
N_STOPS = 12


def _stops_path(hexapod: Hexapod, stops: np.ndarray):  # type: ignore[no-untyped-def]
    g = hexapod.geometry
    poses = [g.T_base_home * g.T_platform_tcp] + [pin.XYZQUATToSE3(p) * g.T_platform_tcp for p in stops]
    limits = MotionLimits(feed=0.3, accel=4.0, jerk=80.0)
    return concatenate(*(linear_move(a, b, limits, dt=1e-4, dwell=0.1) for a, b in itertools.pairwise(poses)))


@pytest.mark.slow
def test_twin_runs_on_the_true_machine_and_the_calibration_recovers_it(hexapod: Hexapod) -> None:
    rng = np.random.default_rng(3)
    nominal = hexapod.geometry
    machine = random_true_machine(nominal, rng)
    true = machine.geometry
    solver = ForwardSolver(ModelAnchors.from_arrays(true.base_anchors, true.platform_anchors,
                                                    true.length_min, true.length_max),
                           home=nominal.home_pose, compile=False)
    stops = DEFAULT_WORKSPACE.sample(nominal, N_STOPS, rng)
    run = simulate_hexapod(hexapod, _stops_path(hexapod, stops), seed=5, solver=solver,
                           true_geometry=true, length_offsets_m=machine.length_offsets)
    # the truth is the true machine's: its lengths reproduce the reference platform poses, and the
    # encoders read them less the length offsets (homed at the first sample)
    np.testing.assert_allclose(strut_lengths(true.base_anchors, true.platform_anchors, run.platform_poses),
                               run.lengths, atol=1e-9)
    np.testing.assert_allclose(true_parameters(machine).tcp_poses(run.platform_poses), run.tcp_poses,
                               atol=1e-12)
    np.testing.assert_allclose(run.recording.encoders[0], run.lengths[0] - machine.length_offsets, atol=1e-12)
    # the last sample of each dwell (commanded speed zero) is a measured pose of a commissioning
    # run, read by a 6-DoF tracker (the simulated truth plus 5 um and 20 urad)
    still = (np.linalg.norm(run.commanded.velocity, axis=1) == 0) & (np.linalg.norm(run.commanded.omega,
                                                                                   axis=1) == 0)
    picks = np.flatnonzero(still[:-1] & ~still[1:])[1:]  # dwell ends; the first is home
    picks = np.r_[picks, len(still) - 1]
    assert len(picks) == N_STOPS
    ref = LaserTracker(std_m=5e-6, ppm=0.0, orientation_std_rad=20e-6).measure(run.tcp_poses[picks], rng)
    data = check_reference(run.recording.encoders[picks], ref, nominal, source="twin")
    # the encoders also carry the screw's lead error, backlash and the residual vibration: the
    # calibration absorbs what it can of them; the TCP residual must still fall well below the
    # nominal model's error on the same data
    result = calibrate_machine(nominal, data, InstrumentNoise(position_std_m=5e-6, orientation_std_rad=20e-6,
                                                              encoder_std_m=5e-6))
    before = run.tcp_poses[picks, :3] - _nominal_tcp(hexapod, data.encoders, run.platform_poses[picks])
    assert result.position_rms_m < 0.5 * np.sqrt(np.mean(np.sum(before**2, axis=1)))


def _nominal_tcp(hexapod: Hexapod, encoders: np.ndarray, guess: np.ndarray) -> np.ndarray:
    from hexapod.calibration.job import nominal_parameters
    from kinematics.calibration_model import forward_poses

    nominal = nominal_parameters(hexapod.geometry)
    return nominal.tcp_poses(forward_poses(nominal, encoders, guess))[:, :3]
