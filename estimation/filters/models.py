"""Linear state-space models of one strut: the paper's and the project's.

Both are continuous-time models discretised exactly (van Loan) at the
sample period ``dt``, so ``F`` and ``Q`` agree with each other and with the
continuous noise densities the user sets.

The paper's Eq. 11 (its ``Q``) is misprinted: it is not symmetric (one
off-diagonal term reads ``t²/8``, its mirror ``t²/6``), so it cannot be a
covariance. We use the exact discretisation of a continuous white-noise jerk
of spectral density ``q`` [(m/s³)²/Hz = m²/s⁵]:

    Q = q · [[dt⁵/20, dt⁴/8, dt³/6],
             [dt⁴/8,  dt³/3, dt²/2],
             [dt³/6,  dt²/2, dt   ]]

which is :func:`filterpy.common.Q_continuous_white_noise` (``dim=3``) and
what :func:`van_loan` returns for the same model.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.linalg import expm

from estimation.errors import ConfigError

__all__ = [
    "StateSpaceModel",
    "StrutModelSpec",
    "paper_model",
    "strut_model",
    "van_loan",
    "white_jerk_q",
]


def _frozen(array: np.ndarray) -> np.ndarray:
    out = np.array(array, dtype=float)
    out.setflags(write=False)
    return out


def _positive(name: str, value: float, *, allow_zero: bool = False) -> float:
    value = float(value)
    ok = value >= 0.0 if allow_zero else value > 0.0
    if not np.isfinite(value) or not ok:
        bound = ">= 0" if allow_zero else "> 0"
        raise ConfigError(f"{name}: {value!r}; expected a finite value {bound}")
    return value


@dataclass(frozen=True)
class StateSpaceModel:
    """A discrete linear-Gaussian model ``x' = F x + w``, ``z = H x + v``.

    Attributes
    ----------
    F, Q
        ``(n, n)`` transition and process-noise covariance over one step.
    H, R
        ``(m, n)`` measurement matrix and ``(m, m)`` measurement covariance.
    C
        ``(k, n)`` output rows: the quantities a user wants from the state
        (``output_names``), e.g. strut-end position ``p = x_m + δ``.
    dt
        Sample period [s].
    """

    F: np.ndarray
    Q: np.ndarray
    H: np.ndarray
    R: np.ndarray
    C: np.ndarray
    dt: float
    state_names: tuple[str, ...]
    measurement_names: tuple[str, ...]
    output_names: tuple[str, ...] = field(default=("position", "velocity", "acceleration"))

    def __post_init__(self) -> None:
        n, m = len(self.state_names), len(self.measurement_names)
        shapes = {"F": (n, n), "Q": (n, n), "H": (m, n), "R": (m, m),
                  "C": (len(self.output_names), n)}
        for name, shape in shapes.items():
            array = _frozen(getattr(self, name))
            if array.shape != shape:
                raise ConfigError(f"StateSpaceModel.{name}: shape {array.shape}; expected {shape}")
            if not np.all(np.isfinite(array)):
                raise ConfigError(f"StateSpaceModel.{name}: non-finite entry; expected finite")
            object.__setattr__(self, name, array)
        _positive("StateSpaceModel.dt", self.dt)

    @property
    def dim_x(self) -> int:
        """Number of states ``n``."""
        return len(self.state_names)

    @property
    def dim_z(self) -> int:
        """Number of measurement channels ``m``."""
        return len(self.measurement_names)

    def output(self, name: str) -> np.ndarray:
        """Row ``(n,)`` of :attr:`C` for output ``name`` (``'position'``, ...)."""
        if name not in self.output_names:
            raise ConfigError(f"output {name!r}: unknown; expected one of {self.output_names}")
        return self.C[self.output_names.index(name)]


def white_jerk_q(dt: float, q: float) -> np.ndarray:
    """Exact ``(3, 3)`` process noise of ``[x, v, a]`` under white jerk.

    ``q`` is the two-sided spectral density of the jerk [(m/s³)²/Hz]; the
    result equals ``filterpy.common.Q_continuous_white_noise(3, dt, q)``.
    """
    dt = _positive("dt", dt)
    q = _positive("q", q, allow_zero=True)
    return q * np.array([
        [dt**5 / 20, dt**4 / 8, dt**3 / 6],
        [dt**4 / 8, dt**3 / 3, dt**2 / 2],
        [dt**3 / 6, dt**2 / 2, dt],
    ])


def van_loan(A: np.ndarray, Qc: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Discretise ``ẋ = A x + w``, ``E[w wᵀ] = Qc δ(t)`` exactly over ``dt``.

    Parameters
    ----------
    A, Qc
        ``(n, n)`` continuous system matrix and noise spectral density
        (already mapped to the states, i.e. ``G Qc Gᵀ``).
    dt
        Step [s].

    Returns
    -------
    F, Q
        ``(n, n)`` transition ``exp(A dt)`` and ``∫ exp(A s) Qc exp(A s)ᵀ ds``.
    """
    A = np.asarray(A, dtype=float)
    Qc = np.asarray(Qc, dtype=float)
    n = A.shape[0]
    M = np.zeros((2 * n, 2 * n))
    M[:n, :n] = -A
    M[:n, n:] = Qc
    M[n:, n:] = A.T
    E = expm(M * _positive("dt", dt))
    F = E[n:, n:].T
    Q = F @ E[:n, n:]
    return F, 0.5 * (Q + Q.T)


def paper_model(dt: float, q: float, r_encoder: float, r_accel: float | None = None
                ) -> StateSpaceModel:
    """The paper's constant-acceleration filter model (Eqs. 8-9).

    State ``[x, v, a]`` (m, m/s, m/s²), ``F`` = Eq. 8, ``Q`` = exact white
    jerk of density ``q`` [(m/s³)²/Hz] (not the misprinted Eq. 11), encoder
    measurement ``H = [1, 0, 0]`` with variance ``r_encoder`` [m²]. With
    ``r_accel`` [(m/s²)²] the (corrected) accelerometer is a second channel
    measuring ``a``; the paper feeds its inertial data this way.
    """
    F = np.array([[1.0, dt, dt**2 / 2], [0.0, 1.0, dt], [0.0, 0.0, 1.0]])
    H = [[1.0, 0.0, 0.0]]
    R = [[_positive("r_encoder", r_encoder)]]
    names: tuple[str, ...] = ("encoder",)
    if r_accel is not None:
        H = [*H, [0.0, 0.0, 1.0]]
        R = np.diag([R[0][0], _positive("r_accel", r_accel)])
        names = ("encoder", "accel")
    return StateSpaceModel(F=F, Q=white_jerk_q(dt, q), H=np.array(H), R=np.array(R),
                           C=np.eye(3), dt=dt, state_names=("x", "v", "a"),
                           measurement_names=names)


@dataclass(frozen=True)
class StrutModelSpec:
    """Tuning of the project's strut filter (SI units; densities two-sided).

    Attributes
    ----------
    mode_frequency_hz, mode_damping
        Structural mode between nut and strut end: natural frequency [Hz]
        and damping ratio [-].
    q_jerk
        Jerk density of the motor-side motion [(m/s³)²/Hz].
    nut_std_m, nut_frequency_hz, nut_damping
        The nut's offset from the motor side (ball-screw lead error, backlash)
        as a second-order random process: its std [m], corner frequency
        [Hz] and damping [-]. It lets the filter tell a nut that wobbles
        under a stiff encoder from a deflecting structure.
    q_mode
        Density of unmodelled forces on the strut end, as acceleration
        [(m/s²)²/Hz].
    q_bias
        Random-walk density of the accelerometer bias [(m/s²)²/s].
    r_encoder
        Encoder noise variance [m²] (quantisation: ``resolution²/12``).
    r_accel
        Accelerometer white-noise variance per sample [(m/s²)²].
    accel_bandwidth_hz, accel_bandwidth_order
        The accelerometer's own response: a Butterworth low-pass of this
        −3 dB frequency [Hz] and order (1..4) between the strut end's
        acceleration and the reading (its data sheet, ``AccelerometerSpec.
        bandwidth_hz``); 0 leaves it out. A 300 Hz sensor lags a 140 Hz
        mode by ~40°, which a model without it reads as a wrong mode.
    """

    mode_frequency_hz: float = 27.0
    mode_damping: float = 0.05
    q_jerk: float = 50.0
    nut_std_m: float = 4e-6
    nut_frequency_hz: float = 100.0
    nut_damping: float = 0.4
    q_mode: float = 1e-5
    q_bias: float = 1e-6
    r_encoder: float = 0.5e-6**2 / 12
    r_accel: float = 1e-4
    accel_bandwidth_hz: float = 0.0
    accel_bandwidth_order: int = 2

    def __post_init__(self) -> None:
        for name in ("mode_frequency_hz", "q_jerk", "nut_frequency_hz", "nut_damping",
                     "r_encoder", "r_accel"):
            _positive(f"StrutModelSpec.{name}", getattr(self, name))
        for name in ("mode_damping", "nut_std_m", "q_mode", "q_bias", "accel_bandwidth_hz"):
            _positive(f"StrutModelSpec.{name}", getattr(self, name), allow_zero=True)
        order = self.accel_bandwidth_order
        if isinstance(order, bool) or not isinstance(order, int) or not 1 <= order <= 4:
            raise ConfigError(f"StrutModelSpec.accel_bandwidth_order: {order!r}; expected 1..4")

    @property
    def state_names(self) -> tuple[str, ...]:
        """Names of the model's states (:func:`strut_model`)."""
        if self.accel_bandwidth_hz == 0.0:
            return STRUT_STATES
        return (*STRUT_STATES, *(f"s{k + 1}" for k in range(self.accel_bandwidth_order)))


STRUT_STATES = ("x_m", "v_m", "a_m", "e", "e_dot", "d", "d_dot", "b_a")


def _sensor_sections(order: int) -> list[float]:
    """Damping ratios of the Butterworth sections of ``order`` (0.0 marks a first-order section)."""
    zetas = [math.sin(math.pi * (2 * k + 1) / (2 * order)) for k in range(order // 2)]
    return zetas + ([0.0] if order % 2 else [])


def _add_sensor(A: np.ndarray, H: np.ndarray, w_c: float, order: int, u: np.ndarray) -> None:
    """Write the accelerometer's Butterworth response into ``A`` and ``H`` (in place).

    Sections in cascade, the first driven by the acceleration ``u·x`` (a row
    over the states); each second-order section has states ``(y, ẏ/ω_c)``
    and each first-order one ``y``, all in m/s², so the model stays well
    scaled. The reading is the last section's ``y`` (plus the bias).
    """
    i = 8
    drive = u
    for zeta in _sensor_sections(order):
        if zeta == 0.0:
            A[i, :] += w_c * drive
            A[i, i] -= w_c
            out, i = i, i + 1
        else:
            A[i, i + 1] = w_c
            A[i + 1, :] += w_c * drive
            A[i + 1, i] -= w_c
            A[i + 1, i + 1] = -2.0 * zeta * w_c
            out, i = i, i + 2
        drive = np.zeros(A.shape[0])
        drive[out] = 1.0
    H[1, :] = 0.0
    H[1, out] = 1.0
    H[1, 7] = 1.0


def strut_model(spec: StrutModelSpec, dt: float) -> StateSpaceModel:
    """The project's strut model: motor side, nut offset, structural mode, bias.

    State ``[x_m, v_m, a_m, e, ė, d, ḋ, b_a]``: motor-side (encoder) position,
    velocity and acceleration (white jerk); the nut's offset ``e`` from the
    motor side (lead error, backlash) as a damped second-order process
    ``ë = -ω_e² e - 2ζ_e ω_e ė + w_e``; the deflection ``d`` of the strut end
    from the nut, a mode base-excited by the nut,
    ``d̈ = -ω² d - 2ζω ḋ - (a_m + ë)``; the accelerometer bias (random walk).
    The strut end is ``p = x_m + e + d`` and its absolute acceleration
    ``-ω² d - 2ζω ḋ``. Measurements: the encoder sees ``x_m``, the
    accelerometer ``-ω² d - 2ζω ḋ + b_a``. Outputs: strut-end position,
    velocity and acceleration.

    With ``spec.accel_bandwidth_hz`` the accelerometer's own low-pass
    response follows as states ``s1..sk`` (:func:`_add_sensor`), and the
    accelerometer reads their output plus the bias.

    What no accelerometer can see: the slow part of ``e`` (cumulative lead
    error, the backlash offset held at rest) and thermal growth are static
    or slow, and an accelerometer is blind at DC, so they stay in the
    estimate; ``e``'s prior std only keeps that part bounded.
    """
    dt = _positive("dt", dt)
    names = spec.state_names
    n = len(names)
    w = 2 * np.pi * spec.mode_frequency_hz
    c = 2 * spec.mode_damping * w
    we = 2 * np.pi * spec.nut_frequency_hz
    ce = 2 * spec.nut_damping * we
    # Density giving e the stationary variance nut_std_m² (second-order process).
    q_e = spec.nut_std_m**2 * 2 * ce * we * we
    A = np.zeros((n, n))
    A[0, 1] = A[1, 2] = A[3, 4] = A[5, 6] = 1.0
    A[4, 3], A[4, 4] = -we * we, -ce
    A[6, 2], A[6, 3], A[6, 4], A[6, 5], A[6, 6] = -1.0, we * we, ce, -w * w, -c
    g_e = np.zeros(n)
    g_e[4], g_e[6] = 1.0, -1.0
    Qc = np.diag(np.concatenate([[0.0, 0.0, spec.q_jerk, 0.0, 0.0, 0.0, spec.q_mode, spec.q_bias],
                                 np.zeros(n - 8)]))
    Qc += q_e * np.outer(g_e, g_e)
    acceleration = np.zeros(n)
    acceleration[5], acceleration[6] = -w * w, -c
    H = np.zeros((2, n))
    H[0, 0] = 1.0
    H[1, :] = acceleration
    H[1, 7] = 1.0
    if n > 8:
        _add_sensor(A, H, 2 * np.pi * spec.accel_bandwidth_hz, spec.accel_bandwidth_order,
                    acceleration)
    F, Q = van_loan(A, Qc, dt)
    C = np.zeros((3, n))
    C[0, [0, 3, 5]] = 1.0
    C[1, [1, 4, 6]] = 1.0
    C[2] = acceleration
    return StateSpaceModel(F=F, Q=Q, H=H, R=np.diag([spec.r_encoder, spec.r_accel]), C=C,
                           dt=dt, state_names=names, measurement_names=("encoder", "accel"))
