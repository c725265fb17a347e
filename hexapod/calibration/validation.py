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

from hexapod.budget.calibrated import calibrated_sources
from hexapod.budget.iso import axis_test, pose_test
from hexapod.budget.sources import ErrorSource
from hexapod.budget.static import StaticBudget, static_budget
from hexapod.calibration.job import nominal_parameters
from hexapod.calibration.reference import ReferenceData, check_reference
from hexapod.geometry import HexapodGeometry
from hexapod.twin.instruments import LaserTracker
from hexapod.twin.true_machine import TrueMachine
from kinematics.calibration_model import KinematicParameters, forward_poses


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


def iso_rows(geometry: HexapodGeometry, sources: Sequence[ErrorSource], covariance: np.ndarray,
             *, positions_only: bool, seed: int = 0) -> list[dict[str, float | str]]:
    """ISO 9283 (P1..P5) and ISO 230-2 (x, y, z) figures [µm] before and after calibration.

    Simulated on the budget's linear error model (:mod:`hexapod.budget.iso`),
    one machine drawn from the systematic sources (same seed before and after).
    """
    after = calibrated_sources(sources, covariance, orientation_identified=not positions_only)
    rows: list[dict[str, float | str]] = []
    tests = [pose_test(geometry, s, seed=seed) for s in (sources, after)]
    for k in range(len(tests[0].poses)):
        for what in ("position_accuracy", "position_repeatability"):
            rows.append({"figure": f"ISO 9283 P{k + 1} {'AP' if what == 'position_accuracy' else 'RP'}",
                         "before_um": 1e6 * float(getattr(tests[0], what)[k]),
                         "after_um": 1e6 * float(getattr(tests[1], what)[k])})
    for axis in ("x", "y", "z"):
        b, a = (axis_test(geometry, s, axis, seed=seed) for s in (sources, after))
        for label, attr in (("A", "accuracy"), ("E", "systematic"), ("R", "repeatability")):
            rows.append({"figure": f"ISO 230-2 {axis} {label}", "before_um": 1e6 * float(getattr(b, attr)),
                         "after_um": 1e6 * float(getattr(a, attr))})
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
