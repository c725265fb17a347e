"""Validation of a calibration as metrologists do it: held-out poses, ISO figures, the budget before/after.

Static poses: at each pose the encoders read the true lengths less the
true length offsets plus encoder noise, the instrument reads the true TCP
pose plus its noise (:mod:`hexapod.twin.instruments`). The TCP error of a
model at a held-out pose is its forward kinematics of the encoder readings
against the true TCP pose.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from hexapod.budget.calibrated import calibrated_sources
from hexapod.budget.iso import AxisTest, PoseTest, iso9283_poses
from hexapod.budget.sources import ErrorSource
from hexapod.budget.static import StaticBudget, static_budget
from hexapod.calibration.job import nominal_parameters
from hexapod.calibration.reference import ReferenceData, check_reference
from hexapod.geometry import HexapodGeometry
from hexapod.twin.instruments import LaserTracker
from hexapod.twin.true_machine import TrueMachine
from hexapod.workspace import DEFAULT_WORKSPACE, Workspace
from kinematics.calibration_model import KinematicParameters, forward_poses
from kinematics.se3 import xyzquat_to_rt


def true_parameters(machine: TrueMachine) -> KinematicParameters:
    """The kinematic parameters of a true machine."""
    g = machine.geometry
    return KinematicParameters(g.base_anchors, g.platform_anchors, machine.length_offsets, g.tcp_offset)


def static_readings(machine: TrueMachine, platform_poses: np.ndarray, encoder_std_m: float,
                    rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Encoder readings ``(N, 6)`` [m] and true TCP poses ``(N, 7)`` at true platform poses ``(N, 7)``."""
    params = true_parameters(machine)
    encoders = params.encoder_lengths(platform_poses)
    return encoders + encoder_std_m * rng.standard_normal(encoders.shape), params.tcp_poses(platform_poses)


def simulate_reference(machine: TrueMachine, nominal: HexapodGeometry, platform_poses: np.ndarray,
                       tracker: LaserTracker, encoder_std_m: float, rng: np.random.Generator
                       ) -> ReferenceData:
    """What a commissioning run at ``platform_poses`` records, checked like a reference file."""
    encoders, tcp = static_readings(machine, platform_poses, encoder_std_m, rng)
    return check_reference(encoders, tracker.measure(tcp, rng), nominal, source="simulation")


@dataclass(frozen=True, eq=False)
class HeldOut:
    """TCP errors ``(N, 3)`` [m] (base frame) before and after calibration at held-out poses."""

    before: np.ndarray
    after: np.ndarray

    @staticmethod
    def rms(errors: np.ndarray) -> float:
        """RMS radial error [m]."""
        return float(np.sqrt(np.mean(np.sum(errors**2, axis=1))))

    @property
    def rms_before(self) -> float:
        """RMS radial TCP error of the nominal model [m]."""
        return self.rms(self.before)

    @property
    def rms_after(self) -> float:
        """RMS radial TCP error of the calibrated model [m]."""
        return self.rms(self.after)


def tcp_errors(model: KinematicParameters, encoders: np.ndarray, true_tcp: np.ndarray,
               guess: np.ndarray) -> np.ndarray:
    """TCP position errors ``(N, 3)`` [m] of ``model``'s FK of ``encoders`` against ``true_tcp``."""
    predicted = model.tcp_poses(forward_poses(model, encoders, guess))
    return predicted[:, :3] - true_tcp[:, :3]


def held_out(machine: TrueMachine, nominal: HexapodGeometry, calibrated: KinematicParameters,
             platform_poses: np.ndarray, encoder_std_m: float, rng: np.random.Generator) -> HeldOut:
    """TCP errors before and after calibration at held-out true platform poses ``(N, 7)``."""
    encoders, tcp = static_readings(machine, platform_poses, encoder_std_m, rng)
    return HeldOut(tcp_errors(nominal_parameters(nominal), encoders, tcp, platform_poses),
                   tcp_errors(calibrated, encoders, tcp, platform_poses))


@dataclass(frozen=True, eq=False)
class BudgetComparison:
    """The static budget at home with the prior geometry sources and with the calibration's covariance."""

    before: StaticBudget
    after: StaticBudget

    @staticmethod
    def geometry_share(budget: StaticBudget) -> float:
        """Position-variance share of the anchor / calibrated-geometry sources at home."""
        kinds = ("base_anchors", "platform_anchors", "calibrated_geometry")
        share = budget.position_share
        return float(sum(share[k] for k, name in enumerate(budget.names) if name in kinds))

    def rows(self) -> list[dict[str, float | str]]:
        """One row per source: position std [um] and share [%] before and after."""
        before = dict(zip(self.before.names, zip(1e6 * self.before.position_std,
                                                  100 * self.before.position_share, strict=True),
                          strict=True))
        after = dict(zip(self.after.names, zip(1e6 * self.after.position_std,
                                                100 * self.after.position_share, strict=True),
                         strict=True))
        out: list[dict[str, float | str]] = []
        for name in dict.fromkeys([*before, *after]):
            b, a = before.get(name, (0.0, 0.0)), after.get(name, (0.0, 0.0))
            out.append({"source": name, "before_um": float(b[0]), "before_share_pct": float(b[1]),
                        "after_um": float(a[0]), "after_share_pct": float(a[1])})
        out.append({"source": "combined", "before_um": 1e6 * float(self.before.combined_position_std),
                    "before_share_pct": 100.0, "after_um": 1e6 * float(self.after.combined_position_std),
                    "after_share_pct": 100.0})
        return out


def budget_comparison(geometry: HexapodGeometry, sources: Sequence[ErrorSource], covariance: np.ndarray,
                      *, positions_only: bool) -> BudgetComparison:
    """Budget at home before (``sources``) and after (geometry sources replaced by ``covariance``)."""
    after = calibrated_sources(sources, covariance, orientation_identified=not positions_only)
    return BudgetComparison(static_budget(geometry, sources), static_budget(geometry, after))


def _attained(machine: TrueMachine, model: KinematicParameters, tcp_commands: np.ndarray, n_cycles: int,
              encoder_std_m: float, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Deviations of the attained from the commanded TCP: position (cycles, P, 3) [m], rotation vector [rad].

    The controller commands the encoder lengths of ``model``'s IK; the servo holds each encoder
    there within ``encoder_std_m`` per visit, and the true machine ends where those lengths put it.
    """
    platform = model.platform_poses(tcp_commands)
    commanded = model.encoder_lengths(platform)
    truth = true_parameters(machine)
    R_cmd, p_cmd = xyzquat_to_rt(tcp_commands)
    position, rotation = [], []
    for _ in range(n_cycles):
        held = commanded + encoder_std_m * rng.standard_normal(commanded.shape)
        R, p = xyzquat_to_rt(truth.tcp_poses(forward_poses(truth, held, platform)))
        position.append(p - p_cmd)
        rotation.append(Rotation.from_matrix(np.einsum("pji,pjk->pik", R_cmd, R)).as_rotvec())
    return np.array(position), np.array(rotation)


def iso_rows(machine: TrueMachine, nominal: HexapodGeometry, calibrated: KinematicParameters, *,
             encoder_std_m: float, n_cycles: int = 30, seed: int = 0,
             workspace: Workspace = DEFAULT_WORKSPACE) -> list[dict[str, float | str]]:
    """ISO 9283 (P1..P5 ``AP``, ``RP``) and ISO 230-2 (x, y, z: ``A``, ``E``, ``R``) [µm], before and after.

    Static: the true machine driven by the nominal model (before) and by the calibrated one
    (after), ``n_cycles`` visits (ISO 230-2: 5 runs per direction over 11 targets). The machine
    has no reversal error in this static model, so both directions see the same distribution.
    """
    rows: list[dict[str, float | str]] = []
    models = (nominal_parameters(nominal), calibrated)
    p_targets = models[0].tcp_poses(iso9283_poses(nominal, workspace))
    tests = [PoseTest.from_deviations(p_targets, *_attained(machine, m, p_targets, n_cycles, encoder_std_m,
                                                               np.random.default_rng(seed))) for m in models]
    for k in range(len(p_targets)):
        for label, attr in (("AP", "position_accuracy"), ("RP", "position_repeatability")):
            rows.append({"figure": f"ISO 9283 P{k + 1} {label}",
                         "before_um": 1e6 * float(getattr(tests[0], attr)[k]),
                         "after_um": 1e6 * float(getattr(tests[1], attr)[k])})
    targets = np.linspace(-workspace.translation_m, workspace.translation_m, 11)
    for j, axis in enumerate("xyz"):
        offsets = np.zeros((11, 6))
        offsets[:, j] = targets / max(workspace.translation_m, np.finfo(float).tiny)
        commands = models[0].tcp_poses(workspace.poses_from_offsets(nominal, offsets))
        axis_tests = []
        for m in models:
            rng = np.random.default_rng(seed + 1 + j)
            up = _attained(machine, m, commands, 5, encoder_std_m, rng)[0][..., j]
            down = _attained(machine, m, commands, 5, encoder_std_m, rng)[0][..., j]
            axis_tests.append(AxisTest.from_deviations(axis, targets, up, down))
        for label, attr in (("A", "accuracy"), ("E", "systematic"), ("R", "repeatability")):
            rows.append({"figure": f"ISO 230-2 {axis} {label}",
                         "before_um": 1e6 * float(getattr(axis_tests[0], attr)),
                         "after_um": 1e6 * float(getattr(axis_tests[1], attr))})
    return rows


__all__ = [
    "BudgetComparison",
    "HeldOut",
    "budget_comparison",
    "held_out",
    "iso_rows",
    "simulate_reference",
    "static_readings",
    "tcp_errors",
    "true_parameters",
]
