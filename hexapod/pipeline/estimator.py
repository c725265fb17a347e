"""Six strut filters, forward kinematics and covariance: the TCP pose estimator.

One step at time ``t_k``:

1. predict the six strut filters (the project's model of
   :func:`estimation.filters.models.strut_model`, batched over the struts with
   :mod:`estimation.filters.kalman`);
2. convert each accelerometer reading to m/s², compensate its temperature
   drift, and subtract the coupling ``c = −L|u̇|² − u·g``
   (:mod:`kinematics.strut_motion`) computed from the previous pose and the
   predicted strut rates — the approximation: the pose lags by one sample,
   which the ``u̇·dt`` advance corrects to first order, and the platform twist
   comes from the filters' rates through ``J⁻¹`` of the previous pose;
3. update with the encoder and the corrected accelerometer, each channel
   gated by its NIS (rejections are flagged, never silent); a saturated
   accelerometer is not used;
4. forward kinematics of the six fused strut-end lengths, warm-started from
   the previous pose; the length covariance (diagonal: the strut filters are
   independent) is carried to the TCP pose by the linear law
   ``Σ_tcp = Ad · J⁻¹ Σ_L J⁻ᵀ · Adᵀ``, ``Ad = Ad(T_platform_tcp⁻¹)``.

All state has a fixed size; :meth:`PoseEstimator.step` allocates no growing
structure. From the second sample on, the common case of a step (every
channel used, lengths in the stroke, FK converged) runs as one compiled
function (:mod:`hexapod.pipeline.fast_step`) with the same numbers; bad input,
gated, saturated and out-of-stroke samples take the numpy code below.
:meth:`PoseEstimator.run` steps through a recording and optionally smooths
the six strut filters (RTS) before a batched FK of the smoothed lengths.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from estimation.correction.temperature import compensate_temperature
from estimation.errors import DataError
from estimation.filters.models import StateSpaceModel, strut_model
from estimation.sensors.accelerometer import volts_to_acceleration
from estimation.sensors.units import g_to_m_s2
from hexapod.errors import KinematicsError
from hexapod.io.recording import Recording
from hexapod.io.results import PoseFlag
from hexapod.model import Hexapod
from hexapod.pipeline.fast_step import FastStep, fast_step, prepare, sync_pose
from hexapod.pipeline.settings import EstimatorSettings
from hexapod.pipeline.strut_bank import StrutFilterBank
from kinematics import se3_to_xyzquat, tcp_adjoint
from kinematics.covariance import linear_tcp_covariance
from kinematics.forward import ForwardSolver
from kinematics.strut_motion import anchor_skews, coupling_from_twist_inputs

#: FK Jacobian condition number (Frobenius, as ``ForwardResult.condition``)
#: above which a pose is flagged ``NEAR_SINGULAR``: 100× that of the default
#: machine's home (12), 1 % of the limit at which the solver refuses (1e6).
NEAR_SINGULAR_CONDITION = 1e4

if TYPE_CHECKING:
    from hexapod.config import Config

_STRUT_BITS = np.array([int(PoseFlag.strut(i)) for i in range(6)], dtype=np.int64)


@dataclass(frozen=True, eq=False)
class PoseEstimate:
    """The estimate at one sample.

    Attributes
    ----------
    t
        Sample time [s].
    pose
        ``T_base_tcp`` (the last good pose, held, when ``flags`` has ``NO_POSE``).
    covariance
        ``(6, 6)`` TCP pose covariance, local tangent ``[linear, angular]``
        [m², m·rad, rad²] (infinite diagonal with ``NO_POSE``).
    platform_pose
        ``T_base_platform``.
    lengths, length_covariance
        ``(6,)`` fused strut-end lengths [m], ``(6, 6)`` their covariance [m²].
    length_rates
        ``(6,)`` fused strut-end rates [m/s].
    nis
        ``(6,)`` per-strut NIS of the channels used (χ² with ``nis_dof`` dof).
    nis_dof
        ``(6,)`` number of channels in each strut's update.
    flags
        :class:`~hexapod.io.results.PoseFlag` bits.
    """

    t: float
    pose: pin.SE3
    covariance: np.ndarray
    platform_pose: pin.SE3
    lengths: np.ndarray
    length_covariance: np.ndarray
    length_rates: np.ndarray
    nis: np.ndarray
    nis_dof: np.ndarray
    flags: int

    @property
    def ok(self) -> bool:
        """True unless the pose could not be computed at this sample."""
        return not self.flags & PoseFlag.NO_POSE


@dataclass(frozen=True, eq=False)
class EstimatedTrajectory:
    """A batch of estimates (``N`` samples).

    Attributes
    ----------
    t
        ``(N,)`` [s].
    poses, covariances
        ``(N, 7)`` TCP XYZQUAT and ``(N, 6, 6)`` covariances (NaN rows with ``NO_POSE``).
    platform_poses
        ``(N, 7)`` XYZQUAT of ``T_base_platform``.
    lengths, length_variances
        ``(N, 6)`` fused lengths [m] and their variances [m²].
    nis
        ``(N, 6)`` per-strut NIS (causal pass).
    flags
        ``(N,)`` int64 :class:`PoseFlag` bits.
    smoothed
        True when lengths and poses come from the RTS smoother.
    """

    t: np.ndarray
    poses: np.ndarray
    covariances: np.ndarray
    platform_poses: np.ndarray
    lengths: np.ndarray
    length_variances: np.ndarray
    nis: np.ndarray
    flags: np.ndarray
    smoothed: bool = False

    def __len__(self) -> int:
        return int(self.t.shape[0])


def tcp_covariance(
    J_lengths_pose: np.ndarray, length_covariance: np.ndarray, T_platform_tcp: pin.SE3
) -> np.ndarray:
    """Linearised TCP covariance ``(..., 6, 6)`` from the length covariance ``(..., 6, 6)``.

    ``Σ_platform = J⁻¹ Σ_L J⁻ᵀ`` (implicit-function theorem on ``L(T) = L``),
    then ``Σ_tcp = Ad Σ_platform Adᵀ`` with ``Ad = Ad(T_platform_tcp⁻¹)``,
    because ``T exp(ξ) T_pc = T T_pc exp(Ad(T_pc⁻¹) ξ)``.
    """
    return linear_tcp_covariance(np.linalg.inv(J_lengths_pose), length_covariance,
                                 tcp_adjoint(T_platform_tcp))


class PoseEstimator:
    """Streaming and batch TCP pose estimation from six encoders and six accelerometers.

    Parameters
    ----------
    hexapod
        The machine (geometry and Pinocchio model).
    settings
        Strut filters, sensors, gates: an :class:`EstimatorSettings`, or the
        project's TOML :class:`hexapod.config.Config` (through
        :meth:`EstimatorSettings.from_config`); default :class:`EstimatorSettings()`.
    dt
        Sample period [s] the filters are discretised for (default 1 ms);
        :meth:`run` uses the recording's own period.
    solver
        A :class:`kinematics.forward.ForwardSolver` to reuse (building one
        compiles code); by default one is built on ``hexapod.model``.
    compiled_step
        Run the common case of :meth:`step` as one compiled function
        (:mod:`hexapod.pipeline.fast_step`; same numbers, several times
        faster) when a C compiler is available; False: numpy only.
    """

    def __init__(
        self,
        hexapod: Hexapod,
        settings: EstimatorSettings | Config | None = None,
        *,
        dt: float = 1e-3,
        solver: ForwardSolver | None = None,
        compiled_step: bool = True,
    ) -> None:
        self.hexapod = hexapod
        self.compiled_step = bool(compiled_step)
        if settings is None:
            settings = EstimatorSettings()
        elif not isinstance(settings, EstimatorSettings):
            settings = EstimatorSettings.from_config(settings)
        self.settings: EstimatorSettings = settings
        geometry = hexapod.geometry
        self._a, self._b = geometry.base_anchors, geometry.platform_anchors
        self._b_skews = anchor_skews(self._b)
        self._T_pc = geometry.T_platform_tcp
        self._Ad_tcp_platform = tcp_adjoint(geometry.T_platform_tcp)
        self._solver = solver if solver is not None else ForwardSolver.from_model(
            hexapod.model, home=geometry.home_pose)
        self._stroke = (geometry.length_min, geometry.length_max)
        accels = self.settings.accelerometers
        self._range = np.array([s.range_m_s2 - 1.5 * s.lsb_m_s2 for s in accels])
        self._same_specs = all(s == accels[0] for s in accels)
        self.set_dt(dt)

    # ------------------------------------------------------------------ set-up
    def set_dt(self, dt: float) -> None:
        """Discretise the strut filters for the sample period ``dt`` [s] and reset."""
        if not (np.isfinite(dt) and dt > 0):
            raise DataError(f"dt: {dt!r} s; expected a finite period > 0")
        self.dt = float(dt)
        self.models: tuple[StateSpaceModel, ...] = tuple(
            strut_model(spec, self.dt) for spec in self.settings.filters)
        names = self.models[0].state_names
        self.bank = StrutFilterBank(self.models, self.settings.P0(names), self.settings.gate,
                                    self.settings.max_rejections, self.settings.filter_mode)
        self._i_encoder = names.index("x_m")
        self._i_bias = names.index("b_a")
        self.reset()

    def reset(self) -> None:
        """Forget the state: the next :meth:`step` starts the filters afresh."""
        self._k = 0
        self._t = float("nan")
        self._t0 = float("nan")
        self._set_pose(self.hexapod.geometry.home_pose.copy())
        self._c0 = np.zeros(6)
        self._solver.reset(self._pose)
        # The compiled step (hexapod.pipeline.fast_step): built at the first
        # step after the start (it needs c0); None until then; False when
        # unavailable or not wanted.
        self._fast: FastStep | bool | None = None if self.compiled_step else False
        self._fast_stale = True  # its input state must be loaded from the bank
        self._pose_stale = False  # the pose kinematics must be loaded from it

    def _set_pose(self, pose: np.ndarray) -> None:
        # The kinematics of the current platform pose, computed once per
        # sample and shared by the covariance and the next step's coupling.
        # This is kinematics.ik_jacobian written out for one pose: the
        # general function's conversions and checks cost more than the
        # whole rest of a step (a test keeps the two equal).
        self._pose = pose
        T = pin.XYZQUATToSE3(pose)
        R = T.rotation
        s = T.translation + self._b @ R.T - self._a
        L = np.sqrt(np.einsum("ij,ij->i", s, s))
        u = s / L[:, None]
        u_local = u @ R
        J = np.empty((6, 6))
        J[:, :3] = u_local
        J[:, 3:] = np.einsum("ijk,ik->ij", self._b_skews, u_local)
        self._T_platform, self._R_pose, self._L_pose, self._u_pose = T, R, L, u
        self._J = J
        self._J_inv = np.linalg.inv(J)

    # ------------------------------------------------------------------ helpers
    @staticmethod
    def _vector(name: str, value: np.ndarray, unit: str) -> np.ndarray:
        array = np.asarray(value, dtype=float)
        if array.shape != (6,):
            raise DataError(f"{name}: shape {array.shape}; expected (6,) {unit}")
        if not np.isfinite(array).all():
            i = int(np.flatnonzero(~np.isfinite(array))[0])
            raise DataError(f"{name}[{i}] (leg {i + 1}): {array[i]} sample; expected finite {unit}")
        return array

    def _accel_si(self, accels: np.ndarray, temperatures: np.ndarray | None
                  ) -> tuple[np.ndarray, np.ndarray]:
        """Readings in m/s², temperature-compensated, and the saturation mask.

        Saturation is judged on the reading itself (within 1.5 LSB of the
        range), before the compensation moves it.
        """
        units, specs = self.settings.accel_units, self.settings.accelerometers
        # Six equal specs (the default): one vectorised call, the same numbers.
        same = self._same_specs
        if units == "V":
            a = volts_to_acceleration(accels, specs[0]) if same else np.array(
                [float(volts_to_acceleration(accels[i], specs[i])) for i in range(6)])
        elif units == "g":
            a = g_to_m_s2(accels)
        else:
            a = accels
        saturated = np.abs(a) >= self._range
        if temperatures is not None:
            a = compensate_temperature(a, temperatures, specs[0]) if same else np.array(
                [float(compensate_temperature(a[i], temperatures[i], specs[i]))
                 for i in range(6)])
        return a, saturated

    @staticmethod
    def _flag(mask: np.ndarray, what: PoseFlag) -> int:
        if not mask.any():
            return 0
        return int(what) | int(np.bitwise_or.reduce(_STRUT_BITS[mask]))

    # ------------------------------------------------------------------ streaming
    def step(
        self,
        t: float,
        encoders: np.ndarray,
        accels: np.ndarray,
        temperatures: np.ndarray | None = None,
    ) -> PoseEstimate:
        """Fuse one sample of the six struts and return the TCP pose estimate.

        Parameters
        ----------
        t
            Sample time [s]; each step must follow the last by ``dt`` (±1 %).
        encoders
            ``(6,)`` encoder strut lengths [m].
        accels
            ``(6,)`` accelerometer readings in ``settings.accel_units``.
        temperatures
            ``(6,)`` sensor temperatures [°C], optional.

        Raises
        ------
        DataError
            A non-finite reading (naming the leg), a wrong shape, or a time
            step other than ``dt``.
        """
        if self._k > 0 and self._fast is not False:
            if self._fast is None:
                self._fast = prepare(self) or False
            if self._fast:
                estimate = fast_step(self, self._fast, t, encoders, accels, temperatures)
                if estimate is not None:
                    return estimate
                if self._pose_stale:
                    sync_pose(self, self._fast)
        self._fast_stale = True
        enc = self._vector("encoders", encoders, "m")
        acc_raw = self._vector("accels", accels, self.settings.accel_units)
        temps = None if temperatures is None else self._vector("temperatures", temperatures, "degC")
        t = float(t)
        acc, saturated = self._accel_si(acc_raw, temps)
        bank = self.bank
        if self._k == 0:
            self._start(t, enc, acc)
            c = self._c0
        else:
            step = t - self._t
            if not abs(step - self.dt) <= 0.01 * self.dt:
                raise DataError(
                    f"t: step {step!r} s from {self._t!r} s to {t!r} s; expected dt = "
                    f"{self.dt!r} s ± 1 %"
                )
            bank.predict()
            if self.settings.coupling:
                c = coupling_from_twist_inputs(self._R_pose, self._L_pose, self._u_pose,
                                               self._J_inv, self._b_skews, bank.rates, self.dt)
            else:
                c = self._c0
        z = np.empty((6, 2))
        z[:, 0] = enc
        z[:, 1] = acc - c
        use, rejected, resync, nis = bank.update(z, ~saturated)
        flags = 0
        if rejected.any() or resync.any() or saturated.any():
            flags |= self._flag(rejected[:, 0] | resync, PoseFlag.ENCODER_REJECTED)
            flags |= self._flag(rejected[:, 1] & ~saturated, PoseFlag.ACCEL_REJECTED)
            flags |= self._flag(saturated, PoseFlag.ACCEL_SATURATED)
        if t - self._t0 < self.settings.warmup_s:
            flags |= PoseFlag.WARMUP
        self._t = t
        self._k += 1
        return self._finish(t, nis, use.sum(axis=1), flags)

    def _start(self, t: float, enc: np.ndarray, acc: np.ndarray) -> None:
        self._t0 = t
        try:
            pose = se3_to_xyzquat(self._solver.solve(enc, guess=self.hexapod.geometry.home_pose).pose)
        except KinematicsError:
            pose = self.hexapod.geometry.home_pose.copy()
        self._set_pose(pose)
        self._c0 = coupling_from_twist_inputs(self._R_pose, self._L_pose, self._u_pose,
                                              self._J_inv, self._b_skews, np.zeros(6))
        x0 = np.zeros((6, self.bank.n))
        x0[:, self._i_encoder] = enc
        x0[:, self._i_bias] = acc - self._c0  # at rest: the first reading is bias + gravity
        self.bank.start(x0)

    def _finish(self, t: float, nis: np.ndarray, dof: np.ndarray, flags: int) -> PoseEstimate:
        bank = self.bank
        L = bank.lengths
        var = bank.length_variances
        outside = (L < self._stroke[0]) | (L > self._stroke[1])
        if outside.any():
            flags |= self._flag(outside, PoseFlag.OUT_OF_STROKE) | PoseFlag.NO_POSE
            covariance = np.diag(np.full(6, np.inf))
        else:
            try:
                result = self._solver.solve(L)
            except KinematicsError:
                flags |= PoseFlag.NO_POSE
                covariance = np.diag(np.full(6, np.inf))
            else:
                if result.condition > NEAR_SINGULAR_CONDITION:
                    flags |= PoseFlag.NEAR_SINGULAR
                self._set_pose(pin.SE3ToXYZQUAT(result.pose))
                covariance = linear_tcp_covariance(self._J_inv, np.diag(var), self._Ad_tcp_platform)
        platform = self._T_platform
        return PoseEstimate(t=t, pose=platform * self._T_pc, covariance=covariance,
                            platform_pose=platform, lengths=L, length_covariance=np.diag(var),
                            length_rates=bank.rates, nis=nis, nis_dof=dof, flags=int(flags))

    # ------------------------------------------------------------------ batch
    def run(self, recording: Recording, *, smooth: bool = False,
            progress: bool = False) -> EstimatedTrajectory:
        """Estimate every sample of ``recording`` (causal; RTS-smoothed with ``smooth``).

        The filters are discretised for the recording's median period and
        reset first. With ``progress`` a tqdm bar is shown.
        """
        from hexapod.pipeline.batch import run_recording

        causal, smoothed = run_recording(self, recording, smooth=smooth, progress=progress)
        return smoothed if smoothed is not None else causal


__all__ = [
    "NEAR_SINGULAR_CONDITION",
    "EstimatedTrajectory",
    "PoseEstimate",
    "PoseEstimator",
    "tcp_covariance",
]
