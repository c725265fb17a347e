"""The fast-strut machine of ``bench_widened_twins``: struts at 300–400 mm/s on a 5 mm lead.

A machine larger than the default (base radius 1.0 m, platform 0.5 m, home
height, stroke and TCP offset 1.5× the default's), its struts drawn with
modes of 28–60 Hz (log-uniform) and the model file's screw (5 mm lead, C5
lead error of 4 µm, 8 µm play), on paths 1.5× the default's moves (±30 mm):

- ``plunge``: two cycles of +30 / −30 mm along z at 0.42 m/s and 5 m/s²
  (every strut near 0.36 m/s: the lead error at about 70 Hz);
- ``oblique``: two cycles of ±30 mm along a slanted line with a 1.5° tilt,
  at 0.45 m/s and 5 m/s² (the struts at different speeds);
- ``fast circle``: a 30 mm circle at 0.5 m/s (8 m/s² centripetal), the
  struts near 0.2 m/s, the lead error at about 40 Hz — inside the mode band.

The machine is run through ``hexapod estimate``'s evaluation with no model
file (the estimator's settings are the shipped config's, the geometry the
machine's), identified and told, as the randomised machines are.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from benchmarks._widened import machine_case
from estimation.errors import HexapodError
from hexapod import Hexapod
from hexapod.geometry import DEFAULT_SYMMETRIC, HexapodGeometry
from hexapod.pipeline.settings import EstimatorSettings
from hexapod.twin.randomised import StrutRanges, random_twin
from hexapod.twin.toolpath import MotionLimits, Trajectory, concatenate, linear_move, make_toolpath
from kinematics.forward import ForwardSolver

#: Struts of the fast machine: modes in the band the lead error crosses, the model file's screw.
FAST_RANGES = StrutRanges(mode_frequency_hz=(28.0, 60.0), backlash_m=(8e-6, 8e-6),
                          lead_error_amplitude_m=(4e-6, 4e-6))
PATH_NAMES: tuple[str, ...] = ("plunge", "oblique", "fast circle")


def fast_machine() -> Hexapod:
    """The larger machine: the default layout with 1.0 m / 0.5 m radii, the rest 1.5×."""
    k = 1.5
    d = DEFAULT_SYMMETRIC
    geometry = HexapodGeometry.symmetric(**{
        **d, "base_radius": 1.0, "platform_radius": 0.5, "home_height": k * d["home_height"],
        "length_min": k * d["length_min"], "length_max": k * d["length_max"],
        "tcp_offset": tuple(k * v for v in d["tcp_offset"])}, degrees=True)
    return Hexapod.from_geometry(geometry)


def _reversals(home: pin.SE3, offset: pin.SE3, limits: MotionLimits, dt: float) -> Trajectory:
    there, back = home * offset, home * offset.inverse()
    legs = [linear_move(home, there, limits, dt=dt), linear_move(there, back, limits, dt=dt),
            linear_move(back, there, limits, dt=dt), linear_move(there, back, limits, dt=dt),
            linear_move(back, home, limits, dt=dt)]
    return concatenate(*legs)


def fast_path(name: str, hexapod: Hexapod, dt: float) -> Trajectory:
    """One of :data:`PATH_NAMES` around the machine's home TCP pose, every ``dt`` [s]."""
    g = hexapod.geometry
    home = g.T_base_home * g.T_platform_tcp
    if name == "fast circle":
        return make_toolpath("circle", home, dt=dt, radius=0.03,
                             limits=MotionLimits(feed=0.5, accel=8.5, jerk=300.0))
    limits = MotionLimits(feed=0.42 if name == "plunge" else 0.45, accel=5.0, jerk=150.0)
    if name == "plunge":
        return _reversals(home, pin.SE3(np.eye(3), np.array([0.0, 0.0, 0.03])), limits, dt)
    direction = np.array([0.5, 0.3, 1.0]) / np.linalg.norm([0.5, 0.3, 1.0])
    tilt = pin.exp3(np.radians(1.5) * np.array([1.0, 0.0, 0.0]))
    return _reversals(home, pin.SE3(tilt, 0.03 * direction), limits, dt)


def fast_struts(seeds: list[int], paths: tuple[str, ...], settings: EstimatorSettings,
                progress=None) -> list[dict]:
    """Every seed's fast machine on every path: identified, told and encoder-alone figures."""
    hexapod = fast_machine()
    solver = ForwardSolver.from_model(hexapod.model, home=hexapod.geometry.home_pose)
    rows = []
    for seed in seeds:
        spec = random_twin(seed, FAST_RANGES)
        for name in paths:
            path = fast_path(name, hexapod, 1.0 / (spec.sample_rate_hz * spec.oversample))
            try:
                rows.append({"path": name,
                             **machine_case(hexapod, solver, spec, path, seed, settings)})
            except HexapodError as exc:  # what the command would exit with: no result
                rows.append({"path": name, "seed": seed, "error": f"{type(exc).__name__}: {exc}"})
            if progress is not None:
                progress(rows[-1])
    return rows


__all__ = ["FAST_RANGES", "PATH_NAMES", "fast_machine", "fast_path", "fast_struts"]
