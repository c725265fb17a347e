"""Dietmaier's 40-real-solution platform as published with fkSGP, solved in m, mm and µm.

Source: ``martyushev/fkSGP``, ``python/test1_fkSGP.py`` (the commented "40 real roots by
P. Dietmaier" case: base points ``X``, platform points ``x``, and ``L`` given there as the
squares of the six lengths ``[1, 0.645275, 1.086284, 1.503439, 1.281933, 0.771071]``, the
solver's input convention); Dietmaier (1998), "The Stewart-Gough platform of general
geometry can have 40 real postures". ``tests/kinematics/test_assembly.py`` checks the 40
modes in the published unit; here the same machine in mm must give the same 40 modes,
scaled, since the solvers' tolerances are relative to the machine's size.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from kinematics.assembly import solve_all
from kinematics.forward import ForwardSolver
from kinematics.inverse import strut_lengths
from kinematics.model_anchors import minimal_model

X = np.array([[0, 0, 0], [1.107915, 0, 0], [0.549094, 0.756063, 0], [0.735077, -0.223935, 0.525991],
              [0.514188, -0.526063, -0.368418], [0.590473, 0.094733, -0.205018]])
x = np.array([[0, 0, 0], [0.542805, 0, 0], [0.956919, -0.528915, 0], [0.665885, -0.353482, 1.402538],
              [0.478359, 1.158742, 0.107672], [-0.137087, -0.235121, 0.353913]])
L_SQUARED = np.array([1, 0.645275, 1.086284, 1.503439, 1.281933, 0.771071]) ** 2


def test_dietmaier_40_modes_in_mm_and_um_match_those_in_m():
    lengths = np.sqrt(L_SQUARED)  # fkSGP takes squared lengths; the solver takes lengths
    modes = {}
    for unit, k in (("m", 1.0), ("mm", 1000.0), ("um", 1e6)):
        solver = ForwardSolver.from_model(minimal_model(k * X, k * x))
        modes[unit] = solve_all(solver, k * lengths, n_starts=5000, seed=0)
        assert modes[unit].count == 40, unit
        got = strut_lengths(k * X, k * x, modes[unit].poses)
        assert np.abs(got / (k * lengths) - 1).max() < 1e-12
    # the same 40 poses: match each mm and um mode to its m mode
    m = modes["m"].poses
    for unit, k in (("mm", 1000.0), ("um", 1e6)):
        other = modes[unit].poses.copy()
        other[:, :3] /= k
        for pose in other:
            err = [np.linalg.norm(pin.log6(pin.XYZQUATToSE3(pose).inverse()
                                           * pin.XYZQUATToSE3(ref)).vector) for ref in m]
            assert min(err) < 1e-9, unit
