"""Everything the pose estimator changes per sample, in one object apart from its description.

As Pinocchio keeps ``Model`` (what the machine is) apart from ``Data`` (what
an algorithm computed on it), the estimator keeps :class:`EstimatorSettings`
and the machine (frozen) apart from :class:`EstimatorState` (this module):
the six strut filters' states and covariances, the last pose and the
inverse of its IK Jacobian, the time, the counters, and the consistency
monitor's state. The kernels of :mod:`hexapod.pipeline.kernels` read one
state and write the next; nothing else writes it.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from hexapod.pipeline.bank import BankModel


@dataclass(eq=False)
class EstimatorState:
    """The estimator's per-sample state (fixed size: no structure grows with time).

    Attributes
    ----------
    k
        Samples taken since the start (0: the next sample starts the filters).
    t, t0
        Time of the last sample and of the start [s] (NaN before the start).
    x, P
        ``(6, n)`` and ``(6, n, n)`` strut-filter posteriors at ``t``.
    x_prior, P_prior
        Their predictions at ``t`` before its update (what the smoother needs).
    rejections
        ``(6,)`` consecutive rejected encoder readings per strut.
    restarted
        ``(6,)`` True where a strut's filter restarted at the last sample.
    pose
        ``(7,)`` XYZQUAT of ``T_base_platform``, the last good pose.
    J_inv
        ``(6, 6)`` inverse of the IK Jacobian ``J_lengths_pose`` at ``pose``.
    c0
        ``(6,)`` axial specific force at the start pose at rest [m/s²] (the
        gravity along each strut), the coupling of the no-coupling ablation.
    model
        The bank model of the last step (its ``dt``), or None before the start.
    r_accel_factor
        ``(6,)`` the consistency monitor's de-weighting of each accelerometer (1: none).
    mismatch, mismatch_any
        ``(6,)`` True while the monitor finds a strut's model inconsistent with
        its data; and whether any is (what every step asks first).
    encoder_gate
        ``(6,)`` False where the encoder must not be gated out (a mismatch let
        the gate reject it several times in a row: the encoder is trusted).
    used
        ``(6, 2)`` channels the last update used.
    innovations, innovation_variances
        ``(6, 2)`` the last update's innovations (encoder [m], accelerometer
        [m/s²]) and their predicted variances, before any gate.
    monitor
        The consistency monitor's own state (None until the first update).
    encoder_nut
        ``(6,)`` the encoder compensation's backlash plays (None before the
        first sample, or without compensation).
    epoch
        Counts the starts; a compiled kernel reloads its constants when it changes.
    common_case
        True when ``rejections``, ``restarted`` and ``used`` hold what a step in
        the common case leaves (none, none, all): the compiled steps then need
        not write them again.
    """

    n: int
    k: int = 0
    t: float = float("nan")
    t0: float = float("nan")
    x: np.ndarray = field(init=False)
    P: np.ndarray = field(init=False)
    x_prior: np.ndarray = field(init=False)
    P_prior: np.ndarray = field(init=False)
    rejections: np.ndarray = field(init=False)
    restarted: np.ndarray = field(init=False)
    pose: np.ndarray = field(init=False)
    J_inv: np.ndarray = field(init=False)
    c0: np.ndarray = field(init=False)
    model: BankModel | None = None
    r_accel_factor: np.ndarray = field(init=False)
    mismatch: np.ndarray = field(init=False)
    mismatch_any: bool = False
    encoder_gate: np.ndarray = field(init=False)
    used: np.ndarray = field(init=False)
    innovations: np.ndarray = field(init=False)
    innovation_variances: np.ndarray = field(init=False)
    monitor: object | None = None
    encoder_nut: np.ndarray | None = None
    epoch: int = 0
    common_case: bool = False

    def __post_init__(self) -> None:
        n = self.n
        self.x = np.zeros((6, n))
        self.P = np.zeros((6, n, n))
        self.x_prior = np.zeros((6, n))
        self.P_prior = np.zeros((6, n, n))
        self.rejections = np.zeros(6, dtype=np.int64)
        self.restarted = np.zeros(6, dtype=bool)
        self.pose = np.zeros(7)
        self.pose[6] = 1.0
        self.J_inv = np.eye(6)
        self.c0 = np.zeros(6)
        self.r_accel_factor = np.ones(6)
        self.mismatch = np.zeros(6, dtype=bool)
        self.encoder_gate = np.ones(6, dtype=bool)
        self.used = np.ones((6, 2), dtype=bool)
        self.innovations = np.zeros((6, 2))
        self.innovation_variances = np.ones((6, 2))

    def mark_common_case(self) -> None:
        """No encoder rejected, no restart, both channels of every strut used."""
        if not self.common_case:
            self.rejections[:] = 0
            self.restarted[:] = False
            self.used[:] = True
            self.common_case = True

    @property
    def started(self) -> bool:
        """True once a first sample has started the filters."""
        return self.k > 0


__all__ = ["EstimatorState"]
