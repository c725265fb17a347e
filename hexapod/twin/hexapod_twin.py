"""Digital twin of the six-strut machine: toolpath -> strut physics -> sensors and truth.

Signal path, simulated at ``oversample × sample_rate_hz`` and sampled at
``sample_rate_hz``::

    TCP toolpath -> platform trajectory -> IK: commanded strut lengths
      -> per strut, the physics of the single-strut bed (servo, lead error,
         backlash, structural mode, thermal growth): the true strut-end length
      -> FK of the six true lengths: the true platform and TCP poses
      -> encoder (motor side) and accelerometer at each strut end reading
         L̈ + c, the axial specific force of :mod:`kinematics.strut_motion`
         evaluated on the true pose and the true strut rates.

The platform is rigid and its joints ideal, so the six true lengths fix the
true pose: the coupling term is computed from them exactly (the platform
twist is ``J⁻¹ L̇``), not from the commanded toolpath, which the servo lags by
about a millimetre at 0.1 m/s. Only the tilt leak (``sin β`` times the
transverse specific force, a 1e-3 effect) uses the commanded motion.

The encoders are homed at the first sample (they read the true length there,
as after a machine's calibration); what remains is how lead error, backlash,
servo lag and vibration change along the path.

Each strut has its own :class:`~hexapod.twin.strut_bed.StrutBedSpec` (bias,
tilt, scale factor, mode, backlash, lead-error phase may all differ); its
``move`` field is not used here. Deterministic for a seed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from estimation.sensors.accelerometer import AccelerometerSpec, simulate_accelerometer
from estimation.sensors.encoder import EncoderSpec, simulate_encoder
from hexapod.errors import ConfigError, KinematicsError
from hexapod.geometry import HexapodGeometry
from hexapod.io.recording import Recording
from hexapod.model import Hexapod
from hexapod.twin.floor import floor_acceleration
from hexapod.twin.strut_bed import FLOOR_STREAM, StrutBedSpec, drive_struts
from hexapod.twin.toolpath import MotionLimits, Trajectory, make_toolpath, tcp_to_platform
from kinematics import rt_to_xyzquat, xyzquat_to_rt
from kinematics.forward import ForwardSolver
from kinematics.model_anchors import ModelAnchors
from kinematics.strut_motion import (
    anchor_motion,
    coupling_from_lengths,
    strut_rates,
    transverse_specific_force,
)


def _default_struts() -> tuple[StrutBedSpec, ...]:
    # Six sensors of the same type, each a little different, as on a real
    # machine: bias, tilt and scale error spread around the paper's values,
    # modes between 26 and 31 Hz, and the screws at different phases.
    g = 9.80665
    struts = []
    for i in range(6):
        accel = AccelerometerSpec.kistler_8304b2(
            bias_m_s2=g * 1e-3 * (1.0 + 0.4 * math.sin(1.7 * i + 0.3)),
            tilt_rad=math.radians(0.05 * (1.0 + 0.5 * math.cos(2.1 * i))),
            scale_factor_error=0.005 * (1.0 + 0.6 * math.sin(0.9 * i + 1.0)),
        )
        encoder = EncoderSpec.paper_bed(lead_error_phase_rad=1.05 * i)
        struts.append(StrutBedSpec(mode_frequency_hz=26.0 + i, mode_damping=0.05,
                                   accelerometer=accel, encoder=encoder))
    return tuple(struts)


@dataclass(frozen=True)
class HexapodTwinSpec:
    """The simulated machine's struts and sensors, and the toolpath's limits.

    Attributes
    ----------
    struts
        Six :class:`StrutBedSpec`, leg 1..6; all with the same
        ``sample_rate_hz`` and ``oversample``.
    limits
        Path-speed limits of the toolpaths [m/s, m/s², m/s³, rad/s, ...].
    accel_output
        Unit of the accelerometer columns: ``"m/s2"`` or ``"V"``.
    sample_jitter_s
        Timestamp jitter of the DAQ: each sample is taken up to this far
        [s] from its nominal instant (uniform), in whole physics steps, as
        an acquisition system without a hardware clock does; 0: regular.
    floor_vibration_m_s2, floor_vibration_hz
        The floor under the machine: rms acceleration per base axis [m/s²]
        (0: a still floor) in a band around ``floor_vibration_hz`` [Hz]
        (:mod:`hexapod.twin.floor`). Each strut's mode is shaken by, and its
        accelerometer reads, the part along its axis; encoders and the
        reference stand on the same floor. The struts' own
        ``floor_vibration_*`` fields are the single bed's and not used here.
    """

    struts: tuple[StrutBedSpec, ...] = field(default_factory=_default_struts)
    limits: MotionLimits = field(default_factory=MotionLimits)
    accel_output: str = "m/s2"
    sample_jitter_s: float = 0.0
    floor_vibration_m_s2: float = 0.0
    floor_vibration_hz: float = 15.0

    def __post_init__(self) -> None:
        if len(self.struts) != 6:
            raise ConfigError(f"HexapodTwinSpec.struts: {len(self.struts)} specs; expected 6")
        rates = {(s.sample_rate_hz, s.oversample) for s in self.struts}
        if len(rates) != 1:
            raise ConfigError(
                f"HexapodTwinSpec.struts: sample rates/oversampling {sorted(rates)} differ; "
                "expected one (sample_rate_hz, oversample) for all six"
            )
        if self.accel_output not in ("m/s2", "V"):
            raise ConfigError(
                f"HexapodTwinSpec.accel_output: {self.accel_output!r}; expected 'm/s2' or 'V'"
            )
        if not (math.isfinite(self.sample_jitter_s)
                and 0 <= self.sample_jitter_s < 0.5 / self.sample_rate_hz):
            raise ConfigError(f"HexapodTwinSpec.sample_jitter_s: {self.sample_jitter_s!r}; "
                              f"expected 0 <= jitter < half the period {0.5 / self.sample_rate_hz} s")
        for name in ("floor_vibration_m_s2", "floor_vibration_hz"):
            value = getattr(self, name)
            if not (math.isfinite(value) and (value >= 0 if name.endswith("s2") else value > 0)):
                raise ConfigError(f"HexapodTwinSpec.{name}: {value!r}; expected a finite number "
                                  f"{'>= 0' if name.endswith('s2') else '> 0'}")

    @property
    def sample_rate_hz(self) -> float:
        """DAQ rate [Hz]."""
        return float(self.struts[0].sample_rate_hz)

    @property
    def oversample(self) -> int:
        """Factor of the physics simulation rate over the DAQ rate."""
        return int(self.struts[0].oversample)

    def with_struts(self, **changes: object) -> HexapodTwinSpec:
        """Return a copy with the same field changes applied to all six strut specs."""
        return replace(self, struts=tuple(replace(s, **changes) for s in self.struts))


@dataclass(frozen=True, eq=False)
class TwinRun:
    """One simulated run: the recording a user would have, and the truth.

    Attributes
    ----------
    recording
        Sensors and the reference TCP pose (``recording.reference``).
    tcp_poses, platform_poses
        ``(N, 7)`` true XYZQUAT poses of the TCP and the platform.
    lengths
        ``(N, 6)`` true strut-end lengths [m].
    commanded
        The commanded TCP trajectory at the DAQ rate.
    specific_force
        ``(N, 6)`` true axial specific force at each strut end [m/s²].
    """

    recording: Recording
    tcp_poses: np.ndarray
    platform_poses: np.ndarray
    lengths: np.ndarray
    commanded: Trajectory
    specific_force: np.ndarray


def simulate_hexapod(
    hexapod: Hexapod,
    toolpath: str | Trajectory = "circle",
    spec: HexapodTwinSpec | None = None,
    *,
    seed: int = 0,
    solver: ForwardSolver | None = None,
    true_geometry: HexapodGeometry | None = None,
    length_offsets_m: np.ndarray | None = None,
) -> TwinRun:
    """Simulate the machine following a TCP toolpath; the same seed gives the same run.

    Parameters
    ----------
    hexapod
        The machine (geometry and Pinocchio model).
    toolpath
        A name of :data:`hexapod.twin.toolpath.TOOLPATHS` (around the home
        pose, at ``spec.limits``) or a TCP :class:`Trajectory` sampled at the
        physics rate ``1 / (sample_rate_hz · oversample)``.
    spec
        Struts and sensors; default :class:`HexapodTwinSpec()`.
    seed
        Seed of the sensor noise.
    solver
        Forward-kinematics solver to reuse (building one compiles code); it
        must be built on the true anchors.
    true_geometry
        The real machine when it differs from ``hexapod.geometry`` (anchors,
        TCP offset): the controller commands lengths by the nominal IK, the
        struts, sensors and reference pose live on the true machine.
    length_offsets_m
        ``(6,)`` anchor length minus encoder reading [m]: the encoders read
        the true lengths less these (after homing), default zero.

    Raises
    ------
    KinematicsError
        The true lengths leave the stroke or FK fails along the path.
    """
    spec = HexapodTwinSpec() if spec is None else spec
    geometry = hexapod.geometry
    true = geometry if true_geometry is None else true_geometry
    offsets = np.zeros(6) if length_offsets_m is None else np.asarray(length_offsets_m, dtype=float)
    a, b = true.base_anchors, true.platform_anchors
    os_, dt = spec.oversample, 1.0 / (spec.sample_rate_hz * spec.oversample)
    if isinstance(toolpath, str):
        tcp = make_toolpath(toolpath, geometry.T_base_home * geometry.T_platform_tcp,
                            limits=spec.limits, dt=dt)
    else:
        tcp = toolpath
        if len(tcp) > 1 and not math.isclose(tcp.t[1] - tcp.t[0], dt, rel_tol=1e-9):
            raise ConfigError(
                f"toolpath: sample period {tcp.t[1] - tcp.t[0]!r} s; expected the physics "
                f"period {dt!r} s"
            )
    t = tcp.t - tcp.t[0]
    n = len(tcp) // os_
    commanded = tcp_to_platform(tcp, geometry.T_platform_tcp)
    P_dot, P_ddot = anchor_motion(b, commanded.poses, commanded.velocity, commanded.omega,
                                  commanded.acceleration, commanded.alpha)
    L_cmd, u_cmd, _, _ = strut_rates(geometry.base_anchors, geometry.platform_anchors,
                                     commanded.poses, P_dot)
    L_home = geometry.home_lengths
    rng = np.random.default_rng(seed)
    # The DAQ's sampling instants (a separate stream: jitter leaves the noise as it was).
    jitter = np.rint(np.random.default_rng([seed, 0x717]).uniform(
        -spec.sample_jitter_s, spec.sample_jitter_s, n) / dt).astype(np.int64)
    pick = np.clip(np.arange(n) * os_ + jitter, 0, t.size - 1)
    temperature = np.empty((6, t.size))
    lengths, lengths_dot, lengths_ddot = np.empty((3, t.size, 6))
    encoders = np.empty((n, 6))
    floor = None
    if spec.floor_vibration_m_s2 > 0:
        # One floor under all six struts, along each one's axis; its own random stream.
        floor_xyz = floor_acceleration(t.size, dt, spec.floor_vibration_m_s2,
                                       spec.floor_vibration_hz,
                                       np.random.default_rng([seed, FLOOR_STREAM]), axes=3)
        floor = np.einsum("nij,nj->ni", u_cmd, floor_xyz)
    motors, _, ends, end_vs, end_as = drive_struts(spec.struts, L_cmd - L_home, dt, floor)
    for i, strut in enumerate(spec.struts):
        motor, end, end_v, end_a = motors[:, i], ends[:, i], end_vs[:, i], end_as[:, i]
        temperature[i] = strut.temperature_start_c + strut.temperature_rate_k_per_s * t
        growth = strut.thermal_growth_m_per_k * (temperature[i] - temperature[i, 0])
        lengths[:, i] = L_home[i] + end + growth
        lengths_dot[:, i] = end_v + strut.thermal_growth_m_per_k * strut.temperature_rate_k_per_s
        lengths_ddot[:, i] = end_a
        reading = simulate_encoder(strut.encoder, motor[pick], rng)
        # Homing: the encoder is zeroed so that it reads the true length at
        # the first sample (the machine is calibrated at rest there). Without
        # it a static offset (half the backlash, the lead error at that
        # point) would be an error no sensor of the strut can see.
        encoders[:, i] = reading + (lengths[0, i] - reading[0]) - offsets[i]
    if solver is None:
        solver = ForwardSolver.from_model(hexapod.model, home=geometry.home_pose) if true_geometry is None \
            else ForwardSolver(ModelAnchors.from_arrays(a, b, true.length_min, true.length_max),
                               home=geometry.home_pose)
    fk = solver.solve_batch(lengths, guess=commanded.poses)
    if not fk.ok.all():
        row = int(np.flatnonzero(~fk.ok)[0])
        raise KinematicsError(
            f"twin: forward kinematics failed at t = {t[row]:.4f} s (status "
            f"{int(fk.status[row])}); the toolpath drives a strut out of its stroke?"
        )
    platform = fk.poses
    c = coupling_from_lengths(a, b, platform, lengths_dot)
    axial = lengths_ddot + c
    sensed = axial if floor is None else axial + floor  # the accelerometers read the absolute
    transverse = transverse_specific_force(a, b, commanded.poses, P_ddot)
    accels = np.empty((n, 6))
    for i, strut in enumerate(spec.struts):
        reading = simulate_accelerometer(
            strut.accelerometer, t, sensed[:, i], transverse_specific_force=transverse[:, i],
            temperature_c=temperature[i], rng=rng, output=spec.accel_output,
        )
        accels[:, i] = reading[pick]
    R_p, p_p = xyzquat_to_rt(platform[pick])
    T_pc = true.T_platform_tcp
    tcp_true = rt_to_xyzquat(R_p @ T_pc.rotation, p_p + R_p @ T_pc.translation)
    recording = Recording(
        t=t[pick], encoders=encoders, accels=accels, temperatures=temperature[:, pick].T,
        reference=tcp_true, source="simulation",
    )
    commanded_daq = Trajectory(*(getattr(tcp, name)[pick] for name in (
        "t", "poses", "velocity", "omega", "acceleration", "alpha")))
    return TwinRun(recording=recording, tcp_poses=tcp_true, platform_poses=platform[pick],
                   lengths=lengths[pick], commanded=commanded_daq, specific_force=axial[pick])


__all__ = ["HexapodTwinSpec", "TwinRun", "simulate_hexapod"]

