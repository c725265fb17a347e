"""What a kernel step reads and never writes: the settings, the machine's constants, one sample.

:class:`StepContext` is built once per estimator from the machine and the
:class:`~hexapod.pipeline.settings.EstimatorSettings` (anchors, TCP offset,
stroke, accelerometer ranges, the prior covariance, the gate, the FK solver);
:class:`Sample` is one sample already checked and converted to SI units by the
estimator. Both kernels (:mod:`~hexapod.pipeline.kernels.numpy_step`,
:mod:`~hexapod.pipeline.kernels.compiled_step`) have the signature
``(context, state, sample) -> (state, estimate)``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from hexapod.edge_rules import step_key
from hexapod.edge_rules.units import saturation_limits
from hexapod.model import Hexapod
from hexapod.pipeline.bank import BankModel, bank_model
from hexapod.pipeline.settings import EstimatorSettings
from kinematics import tcp_adjoint
from kinematics.forward import ForwardSolver
from kinematics.strut_motion import anchor_skews

#: Prior std of the motion at a restart (mid-stream: the strut may be moving),
#: bounds of any PKM strut: 1 m/s, 10 m/s². The encoder pins them in a few samples.
RESTART_STD: dict[str, float] = {"v_m": 1.0, "a_m": 10.0}

#: FK Jacobian condition number (Frobenius, as ``ForwardResult.condition``)
#: above which a pose is flagged ``NEAR_SINGULAR``: 100× that of the default
#: machine's home (12), 1 % of the limit at which the solver refuses (1e6).
NEAR_SINGULAR_CONDITION = 1e4


class Sample(NamedTuple):
    """One sample of the six struts, checked and in SI units.

    Attributes
    ----------
    t
        Time [s].
    encoders
        ``(6,)`` encoder strut lengths [m].
    accels
        ``(6,)`` accelerometer readings [m/s²], temperature-compensated.
    accel_ok
        ``(6,)`` False where the accelerometer must not be used (saturated, faulty).
    saturated
        ``(6,)`` True where the reading is at its range limit.
    restart
        True: start the filters afresh at this sample (first sample, a time gap).
    flags
        Flag bits the estimator decided before the kernel (time, faults, model).
    nut
        ``(6,)`` the encoder compensation's backlash state after this sample
        (None without compensation): the estimator keeps it once the sample is taken.
    """

    t: float
    encoders: np.ndarray
    accels: np.ndarray
    accel_ok: np.ndarray
    saturated: np.ndarray
    restart: bool
    flags: int
    nut: np.ndarray | None = None


@dataclass(frozen=True, eq=False)
class StepContext:
    """The constants of one estimator's steps (nothing here changes per sample).

    Attributes
    ----------
    settings
        The estimator's settings.
    solver
        FK solver; kernels always pass it the warm start, so it holds no state
        a kernel depends on.
    base_anchors, platform_anchors, b_skews
        ``(6, 3)`` anchors [m] and ``(6, 3, 3)`` ``[b_i]×``.
    T_platform_tcp, Ad_tcp_platform
        TCP offset and ``Ad(T_platform_tcp⁻¹)`` ``(6, 6)``.
    home_pose
        ``(7,)`` XYZQUAT of the home pose (the FK start of a restart).
    length_min, length_max
        ``(6,)`` stroke [m].
    accel_range
        ``(6,)`` reading magnitude at or above which an accelerometer is saturated [m/s²].
    P0
        ``(6, n, n)`` prior covariance of the start (at rest).
    P_restart
        ``(6, n, n)`` prior covariance of a restart mid-stream (:data:`RESTART_STD`).
    gate
        NIS threshold of one channel.
    dt
        Nominal sample period [s] (steps are discretised with their own length).
    same_accelerometers
        True when the six accelerometer specs are equal (one vectorised conversion).
    """

    settings: EstimatorSettings
    solver: ForwardSolver
    base_anchors: np.ndarray
    platform_anchors: np.ndarray
    b_skews: np.ndarray
    T_platform_tcp: pin.SE3
    Ad_tcp_platform: np.ndarray
    home_pose: np.ndarray
    length_min: np.ndarray
    length_max: np.ndarray
    accel_range: np.ndarray
    P0: np.ndarray
    P_restart: np.ndarray
    gate: float
    dt: float
    same_accelerometers: bool = True
    _models: dict = field(default_factory=dict, repr=False)

    @classmethod
    def build(cls, hexapod: Hexapod, settings: EstimatorSettings, solver: ForwardSolver,
              dt: float) -> StepContext:
        """The context of ``hexapod`` under ``settings`` with ``solver``, nominal period ``dt`` [s]."""
        g = hexapod.geometry
        names = bank_model(settings.filters, dt).state_names
        P0 = np.broadcast_to(settings.P0(names), (6, len(names), len(names))).copy()
        P_restart = P0.copy()
        for name, std in RESTART_STD.items():
            i = names.index(name)
            P_restart[:, i, i] = max(P_restart[0, i, i], std**2)
        accel_range = saturation_limits(settings)
        return cls(settings=settings, solver=solver, base_anchors=g.base_anchors,
                   platform_anchors=g.platform_anchors, b_skews=anchor_skews(g.platform_anchors),
                   T_platform_tcp=g.T_platform_tcp, Ad_tcp_platform=tcp_adjoint(g.T_platform_tcp),
                   home_pose=g.home_pose.copy(), length_min=np.full(6, g.length_min),
                   length_max=np.full(6, g.length_max), accel_range=accel_range, P0=P0,
                   P_restart=P_restart,
                   gate=settings.gate, dt=float(dt),
                   same_accelerometers=all(s == settings.accelerometers[0]
                                           for s in settings.accelerometers))

    @property
    def n(self) -> int:
        """Number of states of each strut filter."""
        return self.P0.shape[-1]

    def model(self, dt: float) -> BankModel:
        """The six strut models discretised for a step of ``dt`` [s] (cached).

        A per-context cache keyed by the step's rounded length
        (:func:`hexapod.edge_rules.step_key`, the length the model is
        discretised with) comes first: hashing six model specs for the shared
        cache costs more than the rest of a step.
        """
        key = step_key(dt)
        model = self._models.get(key)
        if model is None:
            if len(self._models) > 4096:
                self._models.clear()
            model = self._models[key] = bank_model(self.settings.filters, dt,
                                                   self.settings.filter_mode)
        return model


@dataclass(frozen=True, eq=False)
class PoseKinematics:
    """A platform pose's kinematics, shared by the TCP covariance and the next step's coupling.

    ``R`` ``(3, 3)``, strut lengths ``L`` ``(6,)`` [m] and directions ``u``
    ``(6, 3)``, the IK Jacobian ``J`` (``∂L/∂ξ``, local tangent) and its inverse.
    """

    T: pin.SE3
    R: np.ndarray
    L: np.ndarray
    u: np.ndarray
    J: np.ndarray
    J_inv: np.ndarray


def pose_kinematics(context: StepContext, pose: np.ndarray) -> PoseKinematics:
    """:class:`PoseKinematics` of ``pose`` ``(7,)`` (XYZQUAT of ``T_base_platform``).

    This is :func:`kinematics.ik_jacobian` written out for one pose: the
    general function's conversions and checks cost more than the rest of a
    numpy step (a test keeps the two equal).
    """
    T = pin.XYZQUATToSE3(pose)
    R = T.rotation
    s = T.translation + context.platform_anchors @ R.T - context.base_anchors
    L = np.sqrt(np.einsum("ij,ij->i", s, s))
    u = s / L[:, None]
    u_local = u @ R
    J = np.empty((6, 6))
    J[:, :3] = u_local
    J[:, 3:] = np.einsum("ijk,ik->ij", context.b_skews, u_local)
    return PoseKinematics(T, R, L, u, J, np.linalg.inv(J))


__all__ = ["NEAR_SINGULAR_CONDITION", "RESTART_STD", "PoseKinematics", "Sample", "StepContext",
           "pose_kinematics"]
