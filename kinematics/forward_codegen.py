"""The Newton iteration of :mod:`kinematics.forward` as one CasADi function, optionally in C.

``newton_functions(anchors)`` builds, for one geometry, an SX function
``(x0 (7,), L (6,)) -> (x (7,), res (k+1,), κ_F, jump (2,))`` that performs ``k``
unrolled Newton steps on SE(3) from the XYZQUAT pose ``x0``: ``res[j]`` is the max
|length residual| after ``j`` steps, ``κ_F`` the Frobenius condition number of the
dimensionless IK Jacobian at the last iterate, ``jump`` the translation distance and
rotation angle [rad] between ``x0`` and ``x``. Inputs and outputs are in the model's
length unit (m in this project; any unit works); inside, every length is divided by the
machine's length scale ``ℓ`` (:func:`kinematics.model_anchors.anchor_length_scale`), so
the iteration, its step cap and ``κ_F`` (rotation columns of J in ℓ/rad) do not depend on
the unit: a machine in mm takes the same steps as in m. The anchors are constants of the
function, so the compiler folds them. The step is the regularised Gauss–Newton / Newton step of a
square system (see ``_normal_equations``), applied through a first-order retraction.

Code generation: the C source is hashed (with the CasADi version and compiler
flags) and the shared library cached under the user cache directory
(``$XDG_CACHE_HOME`` or ``~/.cache``, sub-folder ``hexapod-pose/casadi``;
:mod:`estimation._infra.compiled`), so a geometry is compiled once per machine.
When no C compiler is found, or compilation fails, the interpreted CasADi
function is used instead.
"""

from __future__ import annotations

import hashlib
import os
import subprocess
import warnings
from dataclasses import dataclass

import casadi as ca
import numpy as np

from estimation._infra.compiled import compile_library
from kinematics import casadi_se3 as cse3
from kinematics.model_anchors import ModelAnchors

#: Newton steps unrolled inside one call.
N_STEPS = 4
#: Largest step of one Newton update [length scales ℓ, rad]; keeps far starts from overshooting.
MAX_STEP = (1.0, 0.5)
#: Relative ridge added to JᵀJ (see ``_normal_equations``).
RIDGE = 1e-14


def residual_and_jacobian(x: ca.SX, L: ca.SX, anchors: ModelAnchors) -> tuple[ca.SX, ca.SX]:
    """Length residuals (6,) [m] and IK Jacobian ∂L/∂ξ (6×6, local [v, ω]) at pose ``x``.

    Strut vectors are formed in the platform frame, ``Rᵀ(p + R b_i - a_i) = Rᵀp + b_i - Rᵀa_i``,
    which is the frame the local Jacobian rows ``[u_i, b_i × u_i]`` need.
    """
    return _residual_and_jacobian(x, L, anchors.base_anchors, anchors.platform_anchors)


def _residual_and_jacobian(
    x: ca.SX, L: ca.SX, base: np.ndarray, platform: np.ndarray
) -> tuple[ca.SX, ca.SX]:
    Rt = cse3.quat_to_matrix(x[3:7]).T
    Rt_p = Rt @ x[0:3]
    rows, res = [], []
    for i in range(6):
        b = ca.DM(platform[i])
        d = Rt_p + b - Rt @ ca.DM(base[i])
        ell = ca.sqrt(ca.dot(d, d))
        u = d / ell  # strut direction in the platform frame
        rows.append(ca.horzcat(u.T, ca.cross(b, u).T))
        res.append(ell - L[i])
    return ca.vertcat(*res), ca.vertcat(*rows)


def _cholesky(H: ca.SX) -> tuple[list[list], list]:
    """Lower Cholesky factor of the SPD 6×6 ``H`` as nested lists, and its inverse diagonal."""
    n = H.shape[0]
    C = [[ca.SX(0)] * n for _ in range(n)]
    inv_diag = [ca.SX(0)] * n
    for j in range(n):
        s = H[j, j] - sum((C[j][k] * C[j][k] for k in range(j)), ca.SX(0))
        C[j][j] = ca.sqrt(s)
        inv_diag[j] = 1 / C[j][j]
        for i in range(j + 1, n):
            t = H[i, j] - sum((C[i][k] * C[j][k] for k in range(j)), ca.SX(0))
            C[i][j] = t * inv_diag[j]
    return C, inv_diag


def _normal_equations(J: ca.SX) -> tuple[ca.SX, list[list], list]:
    """Regularised Gram matrix ``JᵀJ + μI`` (μ = ``RIDGE``·tr/6) and its Cholesky factor.

    Normal equations square the condition number, but the Newton step only needs a
    few correct digits (the residual, evaluated exactly, sets the final accuracy), and
    the ridge keeps the factorisation finite at exact singularities, where the
    condition estimate then saturates near sqrt(36/RIDGE) ≈ 6e7 and is flagged.
    """
    H = J.T @ J
    tr = ca.trace(H)
    H = H + (RIDGE * tr / 6 + 1e-300) * ca.SX.eye(6)
    C, inv_diag = _cholesky(H)
    return H, C, inv_diag


def _chol_solve(C: list[list], inv_diag: list, g: ca.SX) -> ca.SX:
    n = len(C)
    y = [ca.SX(0)] * n
    for i in range(n):
        y[i] = (g[i] - sum((C[i][k] * y[k] for k in range(i)), ca.SX(0))) * inv_diag[i]
    z = [ca.SX(0)] * n
    for i in reversed(range(n)):
        z[i] = (y[i] - sum((C[k][i] * z[k] for k in range(i + 1, n)), ca.SX(0))) * inv_diag[i]
    return ca.vertcat(*z)


def _inverse_frobenius_sq(C: list[list], inv_diag: list) -> ca.SX:
    """‖C⁻¹‖_F² = tr(H⁻¹) for ``H = C Cᵀ``."""
    n = len(C)
    total = ca.SX(0)
    for j in range(n):
        m = [ca.SX(0)] * n
        m[j] = inv_diag[j]
        for i in range(j + 1, n):
            m[i] = -sum((C[i][k] * m[k] for k in range(j, i)), ca.SX(0)) * inv_diag[i]
        total = total + sum((m[i] * m[i] for i in range(j, n)), ca.SX(0))
    return total


def retract(x: ca.SX, delta: ca.SX) -> ca.SX:
    """First-order retraction ``T · exp6(δ) + O(|δ|²)``: enough for quadratic Newton convergence.

    Translation ``p + R v``, rotation ``q ⊗ normalise([ω/2, 1])``; cheaper than ``exp6``.
    """
    p = x[0:3] + cse3.quat_rotate(x[3:7], delta[0:3])
    dq = ca.vertcat(delta[3:6] / 2, 1)
    q = cse3.quat_multiply(x[3:7], dq)
    return ca.vertcat(p, q / ca.sqrt(ca.dot(q, q)))


def newton_iterations(x0: ca.SX, L: ca.SX, anchors: ModelAnchors, n_steps: int
                      ) -> tuple[ca.SX, list[ca.SX], ca.SX]:
    """``n_steps`` unrolled Newton steps from ``x0`` (7,) towards lengths ``L`` (6,), symbolic.

    Returns the last iterate (XYZQUAT, model units), the max |length residual|
    after each of the ``n_steps + 1`` iterates, and the dimensionless IK
    Jacobian at the last iterate (rotation columns in ℓ/rad: multiply them by
    ``anchors.length_scale`` for the Jacobian in model units).
    """
    ell = anchors.length_scale
    base, platform = anchors.base_anchors / ell, anchors.platform_anchors / ell
    Ls = L / ell
    x = ca.vertcat(x0[0:3] / ell, x0[3:7])  # dimensionless from here on
    res_hist = []
    for _ in range(n_steps):
        r, J = _residual_and_jacobian(x, Ls, base, platform)
        res_hist.append(ell * ca.mmax(ca.fabs(r)))
        _, C, inv_diag = _normal_equations(J)
        delta = -_chol_solve(C, inv_diag, J.T @ r)
        nv = ca.norm_2(delta[0:3])
        nw = ca.norm_2(delta[3:6])
        scale = ca.fmin(1.0, ca.fmin(MAX_STEP[0] / ca.fmax(nv, 1e-300),
                                     MAX_STEP[1] / ca.fmax(nw, 1e-300)))
        x = retract(x, scale * delta)
    r, J = _residual_and_jacobian(x, Ls, base, platform)
    res_hist.append(ell * ca.mmax(ca.fabs(r)))
    return ca.vertcat(ell * x[0:3], x[3:7]), res_hist, J


def householder_inverse(A: ca.SX) -> ca.SX:
    """Inverse of a square SX matrix by Householder QR (backward stable, no pivoting needed)."""
    n = A.shape[0]
    Rm = [[A[i, j] for j in range(n)] for i in range(n)]
    Qt = [[ca.SX(1.0 if i == j else 0.0) for j in range(n)] for i in range(n)]
    for k in range(n - 1):
        col = [Rm[i][k] for i in range(k, n)]
        norm = ca.sqrt(sum((c * c for c in col), ca.SX(0)))
        alpha = ca.if_else(col[0] >= 0, -norm, norm)
        v = [col[0] - alpha, *col[1:]]
        vv = sum((c * c for c in v), ca.SX(0))
        beta = ca.if_else(vv > 0, 2 / vv, 0)
        for M in (Rm, Qt):
            for j in range(n):
                s = beta * sum((v[i - k] * M[i][j] for i in range(k, n)), ca.SX(0))
                for i in range(k, n):
                    M[i][j] = M[i][j] - s * v[i - k]
    # back substitution R X = Qᵀ
    X = [[ca.SX(0)] * n for _ in range(n)]
    for j in range(n):
        for i in reversed(range(n)):
            s = Qt[i][j] - sum((Rm[i][k] * X[k][j] for k in range(i + 1, n)), ca.SX(0))
            X[i][j] = s / Rm[i][i]
    return ca.vertcat(*[ca.horzcat(*row) for row in X])


def pose_jump(x0: ca.SX, x: ca.SX) -> ca.SX:
    """Translation distance [model units] and rotation angle [rad] between two XYZQUAT poses."""
    cos_half = ca.fmin(1.0, ca.fabs(ca.dot(x0[3:7], x[3:7])))
    return ca.vertcat(ca.norm_2(x[0:3] - x0[0:3]), 2 * ca.acos(cos_half))


def anchor_digest(anchors: ModelAnchors) -> str:
    """A short hash of the anchors: part of a generated function's name, so that the
    compiled libraries of two geometries loaded into one process never share a symbol."""
    return hashlib.sha256(anchors.base_anchors.tobytes()
                          + anchors.platform_anchors.tobytes()).hexdigest()[:12]


def build_newton_function(
    anchors: ModelAnchors, n_steps: int = N_STEPS, name: str | None = None
) -> ca.Function:
    """The unrolled Newton iteration as an SX ``casadi.Function`` (see the module docstring).

    The default name carries a hash of the anchors, so that the compiled libraries of two
    geometries loaded into one process never share a symbol name.
    """
    if name is None:
        name = f"hexfk_newton_{n_steps}_{anchor_digest(anchors)}"
    x0 = ca.SX.sym("x0", 7)
    L = ca.SX.sym("L", 6)
    x, res_hist, J = newton_iterations(x0, L, anchors, n_steps)
    H, C, inv_diag = _normal_equations(J)
    kappa = ca.sqrt(ca.trace(H) * _inverse_frobenius_sq(C, inv_diag))
    jump = pose_jump(x0, x)
    return ca.Function(
        name, [x0, L], [x, ca.vertcat(*res_hist), kappa, jump],
        ["x0", "L"], ["x", "res", "kappa", "jump"],
    )


def generated_source(f: ca.Function) -> str:
    """The C source CasADi generates for ``f`` (no header)."""
    gen = ca.CodeGenerator(f"{f.name()}.c", {"with_header": False})
    gen.add(f)
    return gen.dump()


def compile_function(f: ca.Function) -> ca.Function | None:
    """Compile ``f`` to a cached shared library and load it; None when that is impossible."""
    try:
        lib = compile_library(f.name(), generated_source(f))
        return None if lib is None else ca.external(f.name(), str(lib))
    except (OSError, subprocess.SubprocessError, RuntimeError) as exc:
        warnings.warn(f"CasADi code generation failed, using the interpreter: {exc}",
                      RuntimeWarning, stacklevel=2)
        return None


@dataclass(frozen=True)
class NewtonFunctions:
    """The Newton function of one geometry (shared, immutable)."""

    step: ca.Function
    n_steps: int
    compiled: bool


class RowMapper:
    """Evaluate a CasADi function on many rows at once: threaded ``map`` + buffer calls.

    Inputs are (n, k_i) row arrays (a (k_i,) input is repeated for every row); outputs
    are (n, m_j) arrays. Rows go through maps of at most ``CHUNK`` rows, built once per
    size and cached: building a map of 10⁵ rows alone costs ~0.1 s, one of 4096 ~3 ms.
    """

    CHUNK = 4096

    def __init__(self, f: ca.Function, n_threads: int | None = None) -> None:
        self.f = f
        self.n_threads = n_threads or os.cpu_count() or 1
        self._maps: dict[int, tuple[ca.Function, object, object]] = {}

    def _map(self, n: int) -> tuple[object, object]:
        if n not in self._maps:
            if len(self._maps) >= 8:
                self._maps = {k: v for k, v in self._maps.items() if k == self.CHUNK}
            m = self.f if n == 1 else self.f.map(n, "thread", self.n_threads)
            self._maps[n] = (m, *m.buffer())
        return self._maps[n][1:]

    def __call__(self, *inputs: np.ndarray) -> list[np.ndarray]:
        n = max(np.shape(a)[0] if np.ndim(a) == 2 else 1 for a in inputs)
        # a column-major (k, n) CasADi block is a row-major (n, k) numpy array
        ins = [np.ascontiguousarray(np.broadcast_to(a, (n, self.f.size1_in(i))), dtype=float)
               for i, a in enumerate(inputs)]
        outs = [np.empty((n, self.f.size1_out(j))) for j in range(self.f.n_out())]
        for lo in range(0, n, self.CHUNK):
            hi = min(n, lo + self.CHUNK)
            buf, ev = self._map(hi - lo)
            for i, a in enumerate(ins):
                buf.set_arg(i, memoryview(a[lo:hi].reshape(-1)))
            for j, a in enumerate(outs):
                buf.set_res(j, memoryview(a[lo:hi].reshape(-1)))
            ev()
        return outs


class NewtonRunner:
    """Calls a :class:`NewtonFunctions` through CasADi's buffer interface.

    The buffers (fixed numpy arrays wired to the function's inputs and outputs) avoid
    the ~20 µs conversion cost of an ordinary CasADi call; a runner is therefore
    not thread-safe, and each solver owns one.
    """

    def __init__(self, fns: NewtonFunctions, n_threads: int | None = None) -> None:
        self.fns = fns
        self.n_threads = n_threads or os.cpu_count() or 1
        k = fns.n_steps
        self._in = [np.zeros(7), np.zeros(6)]
        self._out = [np.zeros(7), np.zeros(k + 1), np.zeros(1), np.zeros(2)]
        self._buf, self._eval = fns.step.buffer()
        for i, a in enumerate(self._in):
            self._buf.set_arg(i, memoryview(a))
        for i, a in enumerate(self._out):
            self._buf.set_res(i, memoryview(a))
        self._rows = RowMapper(fns.step, self.n_threads)

    def call(self, x0: np.ndarray, L: np.ndarray) -> tuple[np.ndarray, np.ndarray, float, np.ndarray]:
        """One call: ``n_steps`` Newton steps from x0 (7,); returns (x, res, κ_F, jump) copies."""
        self._in[0][:] = x0
        self._in[1][:] = L
        self._eval()
        o = self._out
        return o[0].copy(), o[1].copy(), float(o[2][0]), o[3].copy()

    def solve_single(
        self, x0: np.ndarray, L: np.ndarray, tol: float, max_iter: int
    ) -> tuple[np.ndarray, int, float, float, np.ndarray]:
        """Newton from ``x0`` (7,) for lengths ``L`` (6,): (x, iterations, residual, κ_F, jump)."""
        k = self.fns.n_steps
        x, done, jump = x0, 0, None
        while True:
            x_new, res, kappa, jump_call = self.call(x, L)
            jump = jump_call if jump is None else _jump(x0, x_new)
            hit = np.flatnonzero(res <= tol)
            if hit.size or done + k >= max_iter or not np.isfinite(res[-1]):
                iterations = done + (int(hit[0]) if hit.size else k)
                return x_new, iterations, float(res[-1]), kappa, jump
            x, done = x_new, done + k

    def _mapped_call(self, X0: np.ndarray, L: np.ndarray) -> list[np.ndarray]:
        return self._rows(X0, L)

    def solve_batch(
        self, X0: np.ndarray, L: np.ndarray, tol: float, max_iter: int
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Row-wise Newton on (n, 7) starts and (n, 6) lengths; unconverged rows re-enter."""
        n, k = X0.shape[0], self.fns.n_steps
        X = np.array(X0, dtype=float)
        iters = np.zeros(n, dtype=np.int32)
        res = np.full(n, np.inf)
        kappa = np.full(n, np.nan)
        jump = np.zeros((n, 2))
        todo = np.arange(n)
        done = 0
        while todo.size and done < max_iter:
            x_new, r, kap, jmp = self._mapped_call(X[todo], L[todo])
            conv = r <= tol
            first = np.where(conv.any(axis=1), conv.argmax(axis=1), k)
            X[todo] = x_new
            iters[todo] = done + first
            res[todo] = r[:, -1]
            kappa[todo] = kap[:, 0]
            jump[todo] = jmp if done == 0 else _jump_rows(X0[todo], x_new)
            todo = todo[~(r[:, -1] <= tol) & np.isfinite(r[:, -1])]
            done += k
        return X, iters, res, kappa, jump


def _jump(x0: np.ndarray, x: np.ndarray) -> np.ndarray:
    return _jump_rows(x0[None], x[None])[0]


def _jump_rows(X0: np.ndarray, X: np.ndarray) -> np.ndarray:
    """Translation distance [m] and rotation angle [rad] between row poses (n, 7)."""
    dist = np.linalg.norm(X[:, :3] - X0[:, :3], axis=1)
    c = np.minimum(1.0, np.abs(np.sum(X[:, 3:] * X0[:, 3:], axis=1)))
    return np.stack([dist, 2 * np.arccos(c)], axis=1)


#: Newton functions already built in this process, keyed by geometry and compile flag.
_BUILT: dict[tuple[bytes, bytes, bool | None], NewtonFunctions] = {}


def newton_functions(anchors: ModelAnchors, *, compile: bool | None = None) -> NewtonFunctions:
    """Newton function for ``anchors``, compiled to C unless ``compile`` is False."""
    key = (anchors.base_anchors.tobytes(), anchors.platform_anchors.tobytes(), compile)
    if key not in _BUILT:
        f = build_newton_function(anchors)
        fns = NewtonFunctions(f, N_STEPS, False)
        if compile is not False:
            fc = compile_function(f)
            if fc is not None:
                fns = NewtonFunctions(fc, N_STEPS, True)
            elif compile:
                warnings.warn("compile=True but no C compiler works; using the interpreter",
                              RuntimeWarning, stacklevel=2)
        _BUILT[key] = fns
    return _BUILT[key]
