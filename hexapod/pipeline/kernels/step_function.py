"""The estimator's common step as one compiled CasADi function.

:func:`hexapod.pipeline.kernels.numpy_step.numpy_step` is
about forty small array operations, each costing microseconds of Python
overhead. On a sample where nothing unusual happens (every channel passes its
gate, no accelerometer saturates, the fused lengths stay in the stroke and the
warm-started Newton converges within one call) the step is a fixed sequence
of arithmetic, built here as one CasADi function for one geometry and
filter mode and compiled to C with the Newton solver's machinery
(:func:`kinematics.forward_codegen.compile_function`):

1. predict the six strut filters, ``x⁻ = F x`` (full mode also ``P⁻ = F P Fᵀ + Q``);
2. the coupling ``c`` of the previous pose, exactly as
   :func:`kinematics.strut_motion.coupling_from_twist_inputs` (or the
   first-sample ``c0`` without coupling);
3. the update with both channels of every strut: steady mode the constant
   DARE gain, full mode the Joseph form of
   :func:`estimation.filters.kalman.update`; the NIS ``yᵀS⁻¹y`` and the
   per-channel gate values ``y_j²/S_jj``;
4. the Newton FK of :func:`kinematics.forward_codegen.build_newton_function`
   (inlined) from the previous solution;
5. the IK Jacobian at the new pose, its inverse, and
   ``Σ_tcp = Ad J⁻¹ Σ_L J⁻ᵀ Adᵀ``.

The function also returns ``ok``: 1 when every condition of the common case
holds (all inputs finite, no gate exceeded, no reading at its range, lengths in
the stroke, residual, condition number and jump within the solver's limits).
Otherwise the caller discards the outputs and takes the numpy path, which
raises or flags exactly as before. The model matrices, gate and limits are
inputs too, so one library per geometry and mode serves every tuning and
sample period. :mod:`hexapod.pipeline.kernels.compiled_step` calls it from the estimator.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass

import casadi as ca
import numpy as np

from kinematics import casadi_se3 as cse3
from kinematics.forward_codegen import (
    anchor_digest,
    compile_function,
    householder_inverse,
    newton_iterations,
    pose_jump,
    retract,
)
from kinematics.model_anchors import ModelAnchors
from kinematics.strut_motion import GRAVITY_BASE

#: Channels of every strut filter: encoder and accelerometer.
N_CHANNELS = 2


@dataclass(frozen=True)
class StepLayout:
    """Offsets of the fields in the compiled step's input and output vectors.

    ``inputs`` and ``outputs`` map a field name to ``(start, stop)``; the
    state fields (``x``, ``P``, ``pose``, ``J_inv``) come first and in the
    same order in both, so the output state is the next input state.
    """

    inputs: dict[str, tuple[int, int]]
    outputs: dict[str, tuple[int, int]]
    n_state: int

    @property
    def n_in(self) -> int:
        """Length of the input vector."""
        return max(stop for _, stop in self.inputs.values())

    @property
    def n_out(self) -> int:
        """Length of the output vector."""
        return max(stop for _, stop in self.outputs.values())


def _layout(fields: list[tuple[str, int]]) -> dict[str, tuple[int, int]]:
    out, start = {}, 0
    for name, size in fields:
        out[name] = (start, start + size)
        start += size
    return out


def step_layout(mode: str, n: int) -> StepLayout:
    """The :class:`StepLayout` in filter ``mode`` (``"full"``/``"steady"``) for ``n`` filter states."""
    m = N_CHANNELS
    state = [("x", 6 * n), ("P", 6 * n * n if mode == "full" else 0), ("pose", 7), ("J_inv", 36)]
    params = [("F", 6 * n * n), ("H", 6 * m * n), ("C", 6 * 2 * n), ("c0", 6),
              ("range", 6), ("stroke", 12), ("limits", 7), ("Ad", 36)]
    if mode == "full":
        params += [("Q", 6 * n * n), ("R", 6 * m * m)]
    else:
        params += [("K", 6 * n * m), ("S_inv", 6 * m * m), ("S_diag", 6 * m), ("var", 6)]
    inputs = _layout([*state, ("enc", 6), ("acc", 6), ("acc_raw", 6), *params])
    outputs = _layout([*state, ("x_prior", 6 * n), ("P_prior", 6 * n * n if mode == "full" else 0),
                       ("lengths", 6), ("rates", 6), ("length_cov", 36), ("nis", 6),
                       ("cov", 36), ("kappa", 1), ("ok", 1), ("y", 6 * m), ("S_diag", 6 * m)])
    return StepLayout(inputs, outputs, sum(size for _, size in state))


def _mat(v: ca.SX, start: int, rows: int, cols: int) -> ca.SX:
    """The row-major ``(rows, cols)`` block of ``v`` starting at ``start``."""
    return ca.reshape(v[start:start + rows * cols], cols, rows).T


@dataclass(frozen=True)
class StepPattern:
    """Where the strut models' matrices can be non-zero: the compiled step skips the rest.

    Boolean masks (row-major), the union over the six struts and over step
    lengths: ``F`` and ``Q`` ``(n, n)``, ``H`` ``(2, n)``, ``C`` ``(2, n)``.
    The default filter's ``F`` has 39 non-zeros of 100, ``H`` 3 of 20: the
    generated products then cost a quarter of the dense ones.
    """

    F: tuple[tuple[bool, ...], ...]
    Q: tuple[tuple[bool, ...], ...]
    H: tuple[tuple[bool, ...], ...]
    C: tuple[tuple[bool, ...], ...]

    @classmethod
    def of(cls, *models: object) -> StepPattern:
        """The union of the non-zeros of the ``F``, ``Q``, ``H``, ``C`` of bank ``models``."""
        masks = {}
        for name in ("F", "Q", "H", "C"):
            mask = np.zeros(np.shape(getattr(models[0], name))[1:], dtype=bool)
            for model in models:
                mask |= np.any(np.asarray(getattr(model, name)) != 0, axis=0)
            masks[name] = tuple(tuple(bool(v) for v in row) for row in mask)
        return cls(**masks)

    @classmethod
    def dense(cls, n: int) -> StepPattern:
        """No structural zeros."""
        full = tuple(tuple(True for _ in range(n)) for _ in range(n))
        rows = tuple(tuple(True for _ in range(n)) for _ in range(N_CHANNELS))
        return cls(F=full, Q=full, H=rows, C=rows)

    def covers(self, model: object) -> bool:
        """True when every non-zero of ``model``'s matrices lies inside this pattern."""
        return all(not np.any(np.asarray(getattr(model, name))[:, ~np.array(getattr(self, name))])
                   for name in ("F", "Q", "H", "C"))

    def digest(self) -> str:
        """A short hash of the masks (part of the compiled function's name)."""
        bits = "".join("1" if v else "0" for name in ("F", "Q", "H", "C")
                       for row in getattr(self, name) for v in row)
        return hashlib.sha256(bits.encode()).hexdigest()[:8]


def _pattern_mat(v: ca.SX, mask: tuple[tuple[bool, ...], ...]) -> ca.SX:
    """The row-major matrix ``v`` with structural zeros outside ``mask``."""
    rows, cols = len(mask), len(mask[0])
    M = ca.SX(rows, cols)
    for i in range(rows):
        for j in range(cols):
            if mask[i][j]:
                M[i, j] = v[i * cols + j]
    return M


def _symmetric_mat(v: ca.SX, n: int) -> ca.SX:
    """The symmetric ``(n, n)`` matrix of the upper triangle of row-major ``v``."""
    return ca.vertcat(*[ca.horzcat(*[v[min(i, j) * n + max(i, j)] for j in range(n)])
                        for i in range(n)])


def _sym_product(A: ca.SX, B: ca.SX) -> ca.SX:
    """``A Bᵀ`` known to be symmetric: the upper triangle computed, the lower mirrored.

    The entries are summed over the structural non-zeros of the rows only.
    """
    n = A.shape[0]
    rows_a = [[(k, A[i, k]) for k in range(A.shape[1]) if A[i, k].nnz()] for i in range(n)]
    rows_b = [{k: B[j, k] for k in range(B.shape[1]) if B[j, k].nnz()} for j in range(n)]
    M = [[ca.SX(0)] * n for _ in range(n)]
    for i in range(n):
        for j in range(i, n):
            terms = [a * rows_b[j][k] for k, a in rows_a[i] if k in rows_b[j]]
            M[i][j] = M[j][i] = sum(terms[1:], terms[0]) if terms else ca.SX(0)
    return ca.vertcat(*[ca.horzcat(*row) for row in M])


def _coupling(pose: ca.SX, J_inv: ca.SX, L_dot: ca.SX, dt: ca.SX,
              anchors: ModelAnchors) -> ca.SX:
    """``c`` (6,) of :func:`kinematics.strut_motion.coupling_from_twist_inputs`, symbolic."""
    R = cse3.quat_to_matrix(pose[3:7])
    twist = J_inv @ L_dot
    v, w = twist[0:3], twist[3:6]
    g = ca.DM(GRAVITY_BASE)
    c = []
    for i in range(6):
        b = ca.DM(anchors.platform_anchors[i])
        s = pose[0:3] + R @ b - ca.DM(anchors.base_anchors[i])
        L = ca.sqrt(ca.dot(s, s))
        u = s / L
        P_dot = R @ (v + ca.cross(w, b))
        u_dot = (P_dot - ca.dot(u, P_dot) * u) / L
        u_adv = u + u_dot * dt
        u_adv = u_adv / ca.sqrt(ca.dot(u_adv, u_adv))
        c.append(-L * ca.dot(u_dot, u_dot) - ca.dot(u_adv, g))
    return ca.vertcat(*c)


def _strut_functions(mode: str, n: int, pattern: StepPattern) -> tuple[ca.Function, ca.Function]:
    """One strut's prediction and two-channel update as SX functions (mapped over the six).

    ``predict(x, P, F, Q, C) -> (x⁻, P⁻, L̇⁻)``; ``update(x⁻, P⁻, z, H, R | K, S⁻¹,
    S_jj, C, gate) -> (x, P, NIS, gate_ok, L, L̇, var, y, S_jj)`` (the innovations and
    their variances are what the consistency monitor watches). Matrices are row-major
    flat vectors; in steady mode the covariance arguments are absent. Covariances
    are read from their upper triangle and their products formed as symmetric
    ones; the update is the Joseph form of :func:`estimation.filters.kalman.update`
    written as ``A = P⁻ − K H P⁻``, ``P = A − (A Hᵀ) Kᵀ + K R Kᵀ``.
    """
    m = N_CHANNELS
    full = mode == "full"
    x, F, C = ca.SX.sym("x", n), ca.SX.sym("F", n * n), ca.SX.sym("C", 2 * n)
    Fm, Cm = _pattern_mat(F, pattern.F), _pattern_mat(C, pattern.C)
    xp = Fm @ x
    P, Q = ca.SX.sym("P", n * n if full else 0), ca.SX.sym("Q", n * n if full else 0)
    if full:
        Qm = _pattern_mat(Q, pattern.Q)
        Pp = _sym_product(Fm @ _symmetric_mat(P, n), Fm) + Qm
    else:
        Pp = ca.SX(0, 0)
    predict = ca.Function("strut_predict", [x, P, F, Q, C],
                          [xp, ca.reshape(Pp.T, Pp.numel(), 1), Cm[1, :] @ xp])
    xp, Pp_flat = ca.SX.sym("x_prior", n), ca.SX.sym("P_prior", n * n if full else 0)
    z, H, gate = ca.SX.sym("z", m), ca.SX.sym("H", m * n), ca.SX.sym("gate")
    Hm = _pattern_mat(H, pattern.H)
    y = z - Hm @ xp
    if full:
        R = ca.SX.sym("R", m * m)
        Rm, Ppm = _mat(R, 0, m, m), _symmetric_mat(Pp_flat, n)
        PHt = Ppm @ Hm.T
        S = Hm @ PHt + Rm
        S_inv = ca.inv(S)  # 2×2: the explicit inverse
        K = PHt @ S_inv
        P_post = Ppm - _sym_product(K @ S, K)
        S_diag = ca.vertcat(S[0, 0], S[1, 1])
        var = Cm[0, :] @ P_post @ Cm[0, :].T
        gains = [R]
    else:
        Kf, S_inv_f, S_diag = ca.SX.sym("K", n * m), ca.SX.sym("S_inv", m * m), ca.SX.sym("S_diag", m)
        K, S_inv, P_post = _mat(Kf, 0, n, m), _mat(S_inv_f, 0, m, m), ca.SX(0, 0)
        var = ca.SX(0)
        gains = [Kf, S_inv_f, S_diag]
    x_post = xp + K @ y
    gate_ok = ca.logic_and(y[0] * y[0] / S_diag[0] <= gate, y[1] * y[1] / S_diag[1] <= gate)
    update = ca.Function(
        "strut_update", [xp, Pp_flat, z, H, *gains, C, gate],
        [x_post, ca.reshape(ca.densify(P_post).T, P_post.numel(), 1), ca.dot(y, S_inv @ y),
         gate_ok, Cm[0, :] @ x_post, Cm[1, :] @ x_post, var, y, S_diag])
    return predict, update


#: Newton steps of the compiled step's FK. It starts from the last sample's pose
#: advanced by the filters' predicted twist over the step, within ``a·dt²/2`` (a
#: few nm at 1 kHz) of the solution, where one quadratic step reaches the
#: residual tolerance; when it does not, the numpy step (the full solver) takes the sample.
STEP_NEWTON_STEPS = 2


def _pose_function(anchors: ModelAnchors) -> ca.Function:
    """FK, checks and TCP covariance of one sample as an SX function.

    ``(pose, twist_dt, L, var, enc, acc_raw, gate_ok, range, stroke, limits, Ad) ->
    (pose', J⁻¹, Σ_tcp, κ_F, ok)``; ``ok`` as in the module docstring; the
    Newton start is ``pose`` retracted by ``twist_dt`` (6,). ``J⁻¹``
    is that of the last Newton iterate's Jacobian (the pose returned), κ_F
    ``‖J‖_F ‖J⁻¹‖_F`` of the dimensionless Jacobian, as the solver reports it.
    """
    pose, L, var = ca.SX.sym("pose", 7), ca.SX.sym("L", 6), ca.SX.sym("var", 6)
    twist_dt = ca.SX.sym("twist_dt", 6)
    enc, acc_raw, gate_ok = ca.SX.sym("enc", 6), ca.SX.sym("acc_raw", 6), ca.SX.sym("gate_ok", 6)
    rng, stroke, limits = ca.SX.sym("range", 6), ca.SX.sym("stroke", 12), ca.SX.sym("limits", 7)
    Ad = ca.SX.sym("Ad", 36)
    x_new, res, J_scaled = newton_iterations(retract(pose, twist_dt), L, anchors,
                                             STEP_NEWTON_STEPS)
    J_scaled_inv = householder_inverse(J_scaled)
    kappa = ca.sqrt(ca.sumsqr(J_scaled) * ca.sumsqr(J_scaled_inv))
    jump = pose_jump(pose, x_new)
    conds = [res[-1] <= limits[3], kappa <= limits[4], jump[0] <= limits[5],
             jump[1] <= limits[6]]
    for i in range(6):
        conds += [ca.fabs(enc[i]) < np.inf, ca.fabs(acc_raw[i]) < rng[i], gate_ok[i] == 1,
                  L[i] >= stroke[i], L[i] <= stroke[6 + i]]
    ok = conds[0]
    for cond in conds[1:]:
        ok = ca.logic_and(ok, cond)
    # J = J_scaled · diag(1, 1, 1, ℓ, ℓ, ℓ) in model units, so J⁻¹'s rotation rows are /ℓ
    ell = anchors.length_scale
    J_inv = ca.vertcat(J_scaled_inv[0:3, :], J_scaled_inv[3:6, :] / ell)
    A = _mat(Ad, 0, 6, 6) @ J_inv
    cov = _sym_product(A @ ca.diag(var), A)
    return ca.Function("pose_step", [pose, twist_dt, L, var, enc, acc_raw, gate_ok, rng, stroke, limits, Ad],
                       [x_new, ca.reshape(J_inv.T, 36, 1), ca.reshape(cov.T, 36, 1), kappa, ok])


def build_step_function(anchors: ModelAnchors, mode: str, n: int,
                        pattern: StepPattern | None = None, name: str | None = None) -> ca.Function:
    """The common-case estimator step ``(u) -> (y)`` as a CasADi function (module docstring).

    ``u`` and ``y`` are flat vectors laid out by :func:`step_layout`; matrices
    are stored row-major, strut after strut. The six struts share one
    generated prediction and one update (a ``map``), which keeps the C code,
    and its compile time, small.
    """
    lay = step_layout(mode, n)
    m = N_CHANNELS
    full = mode == "full"
    u = ca.MX.sym("u", lay.n_in)

    def cols(key: str, rows: int) -> ca.MX:
        """Field ``key`` as a ``(rows, 6)`` matrix, one column per strut."""
        if not rows:
            return ca.MX(0, 6)
        a, b = lay.inputs[key]
        return ca.reshape(u[a:b], rows, 6)

    def vec(key: str) -> ca.MX:
        a, b = lay.inputs[key]
        return u[a:b]

    limits = vec("limits")  # dt [s], coupling (0/1), gate, residual_tol [m], max_condition, jump
    pattern = pattern if pattern is not None else StepPattern.dense(n)
    predict, update = _strut_functions(mode, n, pattern)
    xp, Pp, L_dot = predict.map(6)(cols("x", n), cols("P", n * n if full else 0),
                                   cols("F", n * n), cols("Q", n * n if full else 0),
                                   cols("C", 2 * n))
    pose = vec("pose")
    c_sym = [ca.SX.sym(k, size) for k, size in
             (("pose", 7), ("J_inv", 36), ("L_dot", 6), ("dt", 1))]
    coupling = ca.Function("coupling", c_sym, [_coupling(
        c_sym[0], _mat(c_sym[1], 0, 6, 6), c_sym[2], c_sym[3], anchors)])
    c = ca.if_else(limits[1] > 0, coupling(pose, vec("J_inv"), L_dot.T, limits[0]), vec("c0"))
    z = ca.vertcat(vec("enc").T, vec("acc").T - c.T)
    gains = [cols("R", m * m)] if full else [cols("K", n * m), cols("S_inv", m * m),
                                             cols("S_diag", m)]
    x, P, nis, gate_ok, L, rates, var, y, S_diag = update.map(6)(
        xp, Pp, z, cols("H", m * n), *gains, cols("C", 2 * n), limits[2])
    if not full:
        var = vec("var").T
    twist_dt = (_mat(vec("J_inv"), 0, 6, 6) @ L_dot.T) * limits[0]
    pose_new, J_inv, cov, kappa, ok = _pose_function(anchors)(
        pose, twist_dt, L.T, var.T, vec("enc"), vec("acc_raw"), gate_ok.T, vec("range"), vec("stroke"),
        limits, vec("Ad"))
    flat = {
        "x": ca.reshape(x, 6 * n, 1), "P": ca.reshape(P, P.numel(), 1), "pose": pose_new,
        "J_inv": J_inv, "x_prior": ca.reshape(xp, 6 * n, 1),
        "P_prior": ca.reshape(Pp, Pp.numel(), 1), "lengths": L.T, "rates": rates.T,
        "length_cov": ca.reshape(ca.diag(var.T), 36, 1), "nis": nis.T, "cov": cov,
        "kappa": kappa, "ok": ok, "y": ca.reshape(y, 6 * m, 1),
        "S_diag": ca.reshape(S_diag, 6 * m, 1),
    }
    # dense: the buffer interface writes only structural non-zeros (diag is sparse)
    out = ca.densify(ca.vertcat(*[flat[key] for key in lay.outputs]))
    if name is None:
        name = f"hexpose_step_{mode}_{n}_{anchor_digest(anchors)}_{pattern.digest()}"
    return ca.Function(name, [u], [out], ["u"], ["y"])


#: Compiled step functions of this process, keyed by geometry, mode and pattern (None: no compiler).
_COMPILED: dict[tuple[bytes, bytes, str, int, StepPattern], ca.Function | None] = {}


def compiled_step_function(anchors: ModelAnchors, mode: str, n: int,
                           pattern: StepPattern | None = None) -> ca.Function | None:
    """The compiled :func:`build_step_function` of ``anchors``, ``mode``, ``n``; None without C.

    Compiled once per process (and, through the cache of
    :func:`kinematics.forward_codegen.compile_function`, once per machine).
    The interpreted function is never used: it is slower than the numpy step.
    """
    key = (anchors.base_anchors.tobytes(), anchors.platform_anchors.tobytes(), mode, n, pattern)
    if key not in _COMPILED:
        _COMPILED[key] = compile_function(step_function(anchors, mode, n, pattern))
    return _COMPILED[key]


#: Built (symbolic) step functions of this process, keyed as :data:`_COMPILED`.
_BUILT: dict[tuple[bytes, bytes, str, int, StepPattern | None], ca.Function] = {}


def step_function(anchors: ModelAnchors, mode: str, n: int,
                  pattern: StepPattern | None = None) -> ca.Function:
    """:func:`build_step_function`, built once per process (building costs ~1 s)."""
    key = (anchors.base_anchors.tobytes(), anchors.platform_anchors.tobytes(), mode, n, pattern)
    if key not in _BUILT:
        _BUILT[key] = build_step_function(anchors, mode, n, pattern)
    return _BUILT[key]


__all__ = ["N_CHANNELS", "STEP_NEWTON_STEPS", "StepLayout", "StepPattern", "build_step_function",
           "compiled_step_function", "step_function", "step_layout"]
