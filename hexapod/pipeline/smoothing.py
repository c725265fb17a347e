"""The segmented RTS smoother of the six strut filters, compiled: what ``run(smooth=True)`` runs.

:func:`estimation.filters.smoother.rts_smooth_arrays` is the reference
recursion (numpy, one backward step of the six struts per Python iteration,
~150 µs a sample). Here the same recursion is a small C loop over the causal
pass's stored history (``(N, 6, n)`` and ``(N, 6, n, n)``, sample-major, as
:mod:`hexapod.pipeline.causal` keeps it), compiled once per machine:

* the gain ``C = P Fᵀ P⁻⁻¹`` from a Cholesky factor of the prediction scaled
  to unit diagonal (it spans 1e-14 m² to 1e-2 (m/s²)²), as the reference
  scales it before inverting;
* where the causal pass held its covariance, consecutive samples share one
  stored ``P``, ``P⁻`` and ``F``: the gain is kept, and once the
  smoothed covariance then stops moving (a change below ``tolerance`` of its
  diagonal's scale) it is held too, so such stretches cost the state update only;
* a break (restart, rejected encoder, unusable accelerometer) starts a new
  segment: nothing is smoothed across it;
* only what the trajectory needs leaves the loop: the smoothed states and the
  smoothed strut-end length variances ``c₀ᵀ Pˢ c₀``.

Without a C compiler the reference recursion runs instead (same numbers
within round-off; a test holds them within 1e-9).
"""

from __future__ import annotations

import ctypes
import subprocess
import warnings

import numpy as np

from estimation._infra.compiled import compile_library
from estimation.filters.smoother import rts_smooth_arrays
from hexapod.pipeline.causal import CovarianceHistory

#: Change of the smoothed covariance (relative to its diagonal's scale) under
#: which a stretch of one gain holds it: the round-off a converged recursion makes.
SMOOTHED_HOLD_TOLERANCE = 1e-15

_SOURCE = r"""
#include <math.h>
#include <stdlib.h>
#include <string.h>

/* NS, the number of states, is a compile-time constant: the row loops below
   (axpy form, j innermost) then unroll and vectorise. */
static int gain(const double* P, const double* F, const double* Pp, double* C,
                double* M, double* A, double* Z, double* d) {
    int i, j, l;
    for (i = 0; i < NS; ++i) {
        if (!(Pp[i * NS + i] > 0.0)) return 1;
        d[i] = 1.0 / sqrt(Pp[i * NS + i]);
    }
    for (i = 0; i < NS; ++i) {
        double* Mi = M + i * NS;
        for (j = 0; j < NS; ++j) {
            Mi[j] = 0.0;
            A[i * NS + j] = d[i] * Pp[i * NS + j] * d[j];
        }
        for (l = 0; l < NS; ++l) {               /* F P, over F's non-zeros */
            double f = F[i * NS + l];
            if (f == 0.0) continue;
            for (j = 0; j < NS; ++j) Mi[j] += f * P[l * NS + j];
        }
        for (j = 0; j < NS; ++j) Mi[j] *= d[i];  /* D F P */
    }
    for (j = 0; j < NS; ++j) {                   /* Cholesky A = L L^T, L in the lower part */
        double s = A[j * NS + j];
        for (l = 0; l < j; ++l) s -= A[j * NS + l] * A[j * NS + l];
        if (!(s > 0.0)) return 1;
        A[j * NS + j] = sqrt(s);
        for (i = j + 1; i < NS; ++i) {
            double t = A[i * NS + j];
            for (l = 0; l < j; ++l) t -= A[i * NS + l] * A[j * NS + l];
            A[i * NS + j] = t / A[j * NS + j];
        }
    }
    for (i = 0; i < NS; ++i) {                   /* L Y = M, all columns at once */
        double* Zi = Z + i * NS;
        for (j = 0; j < NS; ++j) Zi[j] = M[i * NS + j];
        for (l = 0; l < i; ++l) {
            double a = A[i * NS + l];
            for (j = 0; j < NS; ++j) Zi[j] -= a * Z[l * NS + j];
        }
        for (j = 0; j < NS; ++j) Zi[j] /= A[i * NS + i];
    }
    for (i = NS - 1; i >= 0; --i) {              /* L^T Z = Y */
        double* Zi = Z + i * NS;
        for (l = i + 1; l < NS; ++l) {
            double a = A[l * NS + i];
            for (j = 0; j < NS; ++j) Zi[j] -= a * Z[l * NS + j];
        }
        for (j = 0; j < NS; ++j) Zi[j] /= A[i * NS + i];
    }
    for (i = 0; i < NS; ++i)                     /* C^T = D Z */
        for (j = 0; j < NS; ++j) C[j * NS + i] = d[i] * Z[i * NS + j];
    return 0;
}

/* Returns 0, or 1 where a prediction is not positive definite (the caller falls back). */
/* P_prior, P: tables (R, S, n, n); sample k's rows are P_index[k]. */
int SYMBOL(long long N, long long S, long long n, const double* x_prior,
                const double* P_prior, const double* x, const double* P, const long long* P_index,
                const double* F_table, const long long* F_index, const unsigned char* breaks,
                const double* c0, double tolerance, double* xs, double* var,
                long long* gains_made) {
    long long k, s;
    int i, j, l;
    size_t nn = (size_t) (n * n), sn = (size_t) (S * n), snn = (size_t) (S * n * n);
    double* buf = malloc(sizeof(double) * (3 * snn + 5 * nn + 2 * n));
    unsigned char* flags = calloc((size_t) (2 * S), 1);
    if (!buf || !flags) { free(buf); free(flags); return 2; }
    double *Ps_next = buf, *Ps_cur = buf + snn, *C = buf + 2 * snn;
    double *M = buf + 3 * snn, *A = M + nn, *Z = A + nn, *T = Z + nn, *D = T + nn;
    double *dx = D + nn, *dd = dx + n;
    unsigned char *valid = flags, *held = flags + S;
    int status = 0;
    *gains_made = 0;
    memcpy(xs + (N - 1) * sn, x + (N - 1) * sn, sizeof(double) * sn);
    memcpy(Ps_next, P + P_index[N - 1] * snn, sizeof(double) * snn);
    for (k = N - 1; k >= 0 && status == 0; --k) {
        if (k < N - 1) {
            for (s = 0; s < S; ++s) {
                const double* Pk = P + P_index[k] * snn + s * nn;
                const double* Pp = P_prior + P_index[k + 1] * snn + s * nn;
                double* Cs = C + s * nn;
                double* Pn = Ps_next + s * nn;
                double* Pc = Ps_cur + s * nn;
                if (breaks[(k + 1) * S + s]) {
                    memcpy(xs + k * sn + s * n, x + k * sn + s * n, sizeof(double) * n);
                    memcpy(Pc, Pk, sizeof(double) * nn);
                    valid[s] = held[s] = 0;
                    continue;
                }
                /* the gain of k+1 had the same inputs: one held covariance row, one F */
                int same = valid[s] && k + 2 < N && F_index[k + 1] == F_index[k + 2]
                    && !breaks[(k + 2) * S + s] && P_index[k] == P_index[k + 1]
                    && P_index[k + 1] == P_index[k + 2];
                if (!same) {
                    const double* Fk = F_table + F_index[k + 1] * snn + s * nn;
                    if (gain(Pk, Fk, Pp, Cs, M, A, Z, dd)) { status = 1; break; }
                    valid[s] = 1;
                    held[s] = 0;
                    ++*gains_made;
                }
                const double* xn = xs + (k + 1) * sn + s * n;
                const double* xp = x_prior + (k + 1) * sn + s * n;
                for (i = 0; i < NS; ++i) dx[i] = xn[i] - xp[i];
                for (i = 0; i < NS; ++i) {
                    double t = x[k * sn + s * n + i];
                    for (j = 0; j < NS; ++j) t += Cs[i * NS + j] * dx[j];
                    xs[k * sn + s * n + i] = t;
                }
                if (held[s]) {
                    memcpy(Pc, Pn, sizeof(double) * nn);
                } else {
                    for (i = 0; i < NS * NS; ++i) D[i] = Pn[i] - Pp[i];
                    for (i = 0; i < NS; ++i) {   /* T = C D, rows in axpy form */
                        double* Ti = T + i * NS;
                        for (j = 0; j < NS; ++j) Ti[j] = 0.0;
                        for (l = 0; l < NS; ++l) {
                            double c = Cs[i * NS + l];
                            for (j = 0; j < NS; ++j) Ti[j] += c * D[l * NS + j];
                        }
                    }
                    for (i = 0; i < NS; ++i)
                        for (j = i; j < NS; ++j) {
                            double t = Pk[i * NS + j];
                            for (l = 0; l < NS; ++l) t += T[i * NS + l] * Cs[j * NS + l];
                            Pc[i * NS + j] = t;
                            Pc[j * NS + i] = t;
                        }
                    if (same) {
                        double change = 0.0;
                        for (i = 0; i < n; ++i)
                            for (j = 0; j < n; ++j) {
                                double scale = sqrt(fabs(Pc[i * n + i] * Pc[j * n + j]));
                                double c = fabs(Pc[i * n + j] - Pn[i * n + j]) / scale;
                                if (c > change) change = c;
                            }
                        held[s] = change < tolerance;
                    }
                }
            }
            double* swap = Ps_next; Ps_next = Ps_cur; Ps_cur = swap;
        }
        for (s = 0; s < S; ++s) {                /* c0^T Ps c0 of sample k */
            const double* Pn = Ps_next + s * nn;
            const double* c = c0 + s * n;
            double t = 0.0;
            for (i = 0; i < n; ++i)
                for (j = 0; j < n; ++j) t += c[i] * Pn[i * n + j] * c[j];
            var[k * S + s] = t;
        }
    }
    free(buf);
    free(flags);
    return status;
}
"""

#: The compiled smoothers of this process, by number of states (None: no compiler).
_SYMBOLS: dict[int, object | None] = {}


def _symbol(n: int) -> object | None:
    """The compiled smoother for ``n`` states (compiled once per machine), or None."""
    if n not in _SYMBOLS:
        function = None
        name = f"hexpose_rts_{n}"
        try:
            lib = compile_library(name, f"#define NS {n}\n" + _SOURCE.replace("SYMBOL", name))
        except (OSError, subprocess.SubprocessError) as exc:
            warnings.warn(f"compiling the smoother failed, using numpy: {exc}", RuntimeWarning,
                          stacklevel=3)
            lib = None
        if lib is not None:
            function = getattr(ctypes.CDLL(str(lib)), name)
            real, long_ = ctypes.POINTER(ctypes.c_double), ctypes.POINTER(ctypes.c_longlong)
            function.restype = ctypes.c_int
            function.argtypes = [ctypes.c_longlong] * 3 + [real] * 4 + [long_, real, long_,
                ctypes.POINTER(ctypes.c_ubyte), real, ctypes.c_double, real, real, long_]
        _SYMBOLS[n] = function
    return _SYMBOLS[n]


def smooth_history(history: dict[str, np.ndarray], covariances: CovarianceHistory,
                   F_table: np.ndarray, c0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Smoothed states ``(N, 6, n)`` and strut-end length variances ``(N, 6)`` [m²].

    ``history``: the causal pass's ``x_prior``, ``x`` (sample-major),
    ``F_index`` ``(N,)`` and ``breaks`` ``(N, 6)``; ``covariances`` its
    :class:`~hexapod.pipeline.causal.CovarianceHistory`; ``F_table``
    ``(K, 6, n, n)``; ``c0`` ``(6, n)`` the length rows.
    """
    x_prior, x = (np.ascontiguousarray(history[k], dtype=float) for k in ("x_prior", "x"))
    P_prior, P = covariances.tables()
    P_index = np.ascontiguousarray(covariances.index, dtype=np.int64)
    N, S, n = x.shape
    F_index = np.ascontiguousarray(history["F_index"], dtype=np.int64)
    breaks = np.ascontiguousarray(history["breaks"], dtype=np.uint8)
    c0 = np.ascontiguousarray(c0, dtype=float)
    function = _symbol(n)
    if function is not None:
        xs = np.empty_like(x)
        var = np.empty((N, S))
        made = ctypes.c_longlong(0)
        F = np.ascontiguousarray(F_table, dtype=float)

        def ptr(a: np.ndarray, kind: type = ctypes.c_double):  # type: ignore[no-untyped-def]
            return a.ctypes.data_as(ctypes.POINTER(kind))

        status = function(N, S, n, ptr(x_prior), ptr(P_prior), ptr(x), ptr(P),  # type: ignore[operator]
                          ptr(P_index, ctypes.c_longlong), ptr(F),
                          ptr(F_index, ctypes.c_longlong), ptr(breaks, ctypes.c_ubyte), ptr(c0),
                          SMOOTHED_HOLD_TOLERANCE, ptr(xs), ptr(var), ctypes.byref(made))
        if status == 0:
            return xs, var
        if status == 2:
            raise MemoryError("the smoother could not allocate its work space")
    # The reference recursion (strut-major), e.g. for a prediction that is not positive definite.
    P_prior, P = P_prior[P_index], P[P_index]
    x_s, P_s = rts_smooth_arrays(*(np.moveaxis(a, 0, 1) for a in (x_prior, P_prior, x, P)),
                                 F_table, F_index=F_index, breaks=breaks.T.astype(bool))
    return np.moveaxis(x_s, 0, 1), np.einsum("ij,ikjl,il->ki", c0, P_s, c0)


__all__ = ["SMOOTHED_HOLD_TOLERANCE", "smooth_history"]
