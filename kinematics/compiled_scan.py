"""A generated CasADi step function run over many rows by a small C loop: a compiled scan.

A *step function* here is a CasADi function of one input vector ``u`` and one
output vector ``y`` whose first ``n_state`` entries are a state, laid out
alike in both (the output state is the next input state). The scan copies
each row's inputs into ``u`` at ``seq_offset``, evaluates the function, stops
at the first row whose ``y[ok_index]`` is not 1 (leaving the state of the row
before it in ``u``), and otherwise moves the output state into ``u`` and
keeps the chosen entries of ``y`` in one output row. The C loop is compiled
with the function's generated code into one cached library
(:func:`estimation._infra.compiled.compile_library`), so a row costs the
function's arithmetic and two copies: no Python between rows.
"""

from __future__ import annotations

import ctypes
import subprocess
import warnings

import casadi as ca
import numpy as np

from estimation._infra.compiled import compile_library
from kinematics.forward_codegen import generated_source

_DRIVER = """
#include <stdlib.h>
#include <string.h>

CASADI_SYMBOL_EXPORT long long SCAN(casadi_real* u, casadi_real* y, const casadi_real* seq,
        long long n, long long n_seq, long long seq_offset, long long n_state,
        long long ok_index, const long long* keep, long long n_keep, casadi_real* out,
        long long n_groups, const long long* group_index, const long long* group_bounds,
        casadi_real** group_out) {
    long long g;
    casadi_int sz_arg, sz_res, sz_iw, sz_w;
    long long j, i;
    STEP_work(&sz_arg, &sz_res, &sz_iw, &sz_w);
    const casadi_real** arg = malloc(sizeof(casadi_real*) * (sz_arg > 1 ? sz_arg : 1));
    casadi_real** res = malloc(sizeof(casadi_real*) * (sz_res > 1 ? sz_res : 1));
    casadi_int* iw = malloc(sizeof(casadi_int) * (sz_iw > 1 ? sz_iw : 1));
    casadi_real* w = malloc(sizeof(casadi_real) * (sz_w > 1 ? sz_w : 1));
    if (!arg || !res || !iw || !w) { free(arg); free(res); free(iw); free(w); return -1; }
    arg[0] = u;
    res[0] = y;
    for (j = 0; j < n; ++j) {
        memcpy(u + seq_offset, seq + j * n_seq, (size_t) n_seq * sizeof(casadi_real));
        if (STEP(arg, res, iw, w, 0)) break;
        if (y[ok_index] != 1.0) break;
        memcpy(u, y, (size_t) n_state * sizeof(casadi_real));
        casadi_real* row = out + j * n_keep;
        for (i = 0; i < n_keep; ++i) row[i] = y[keep[i]];
        for (g = 0; g < n_groups; ++g) {  /* fields with arrays of their own */
            long long a = group_bounds[g], w = group_bounds[g + 1] - a;
            casadi_real* dst = group_out[g] + j * w;
            for (i = 0; i < w; ++i) dst[i] = y[group_index[a + i]];
        }
    }
    free(arg); free(res); free(iw); free(w);
    return j;
}
"""

_REAL_P = ctypes.POINTER(ctypes.c_double)
_LONG_P = ctypes.POINTER(ctypes.c_longlong)

#: Loaded scan functions of this process, keyed by the step function's name.
_LOADED: dict[str, object | None] = {}


class CompiledScan:
    """The compiled scan of one step function, over caller-owned ``u`` and ``y`` buffers.

    Parameters
    ----------
    function
        The step function ``(u) -> (y)`` (SX or MX; its name names the library,
        so two different functions must not share a name).
    n_state, seq_offset, n_seq, ok_index
        The state's length, where and how many per-row inputs go into ``u``,
        and the index of the ``ok`` flag in ``y``.
    keep
        Indices of ``y`` stored per row.
    groups
        Further index sets of ``y``, each written to an array of its own
        (row ``j`` of a group's ``(≥ m, len(group))`` array); none by default.
    """

    def __init__(self, function: ca.Function, *, n_state: int, seq_offset: int, n_seq: int,
                 ok_index: int, keep: np.ndarray, groups: tuple[np.ndarray, ...] = ()) -> None:
        self.n_state, self.seq_offset, self.n_seq, self.ok_index = (n_state, seq_offset, n_seq,
                                                                    ok_index)
        self.n_in, self.n_out = function.size1_in(0), function.size1_out(0)
        self.keep = np.ascontiguousarray(keep, dtype=np.int64)
        self.width = len(self.keep)
        self.group_widths = tuple(len(g) for g in groups)
        self._group_index = np.ascontiguousarray(np.concatenate([np.zeros(0), *groups]),
                                                 dtype=np.int64)
        self._group_bounds = np.cumsum([0, *self.group_widths], dtype=np.int64)
        name = function.name()
        if name not in _LOADED:
            _LOADED[name] = _load(function)
        self._symbol = _LOADED[name]

    @property
    def available(self) -> bool:
        """False when the scan could not be compiled (no C compiler)."""
        return self._symbol is not None

    def __call__(self, u: np.ndarray, y: np.ndarray, rows: np.ndarray, out: np.ndarray,
                 group_out: tuple[np.ndarray, ...] = ()) -> int:
        """Scan ``rows`` ``(m, n_seq)`` from the state in ``u``; kept outputs into ``out`` ``(≥ m, width)``.

        ``group_out``: one C-contiguous array per group, ``(≥ m, width of the group)``.
        Returns the number of rows taken; ``u`` then holds the state after the last.
        """
        rows = np.ascontiguousarray(rows, dtype=float)
        if not (u.flags.c_contiguous and y.flags.c_contiguous and out.flags.c_contiguous
                and u.shape == (self.n_in,) and y.shape == (self.n_out,)
                and rows.shape[1] == self.n_seq and out.shape[1] == self.width
                and out.shape[0] >= len(rows) and len(group_out) == len(self.group_widths)
                and all(g.flags.c_contiguous and g.dtype == np.float64
                        and g.size >= len(rows) * w
                        for g, w in zip(group_out, self.group_widths, strict=True))):
            raise ValueError("CompiledScan: buffers of the wrong shape or layout")
        pointers = (_REAL_P * max(1, len(group_out)))(*(g.ctypes.data_as(_REAL_P)
                                                        for g in group_out))
        taken = self._symbol(  # type: ignore[misc]
            u.ctypes.data_as(_REAL_P), y.ctypes.data_as(_REAL_P), rows.ctypes.data_as(_REAL_P),
            len(rows), self.n_seq, self.seq_offset, self.n_state, self.ok_index,
            self.keep.ctypes.data_as(_LONG_P), self.width, out.ctypes.data_as(_REAL_P),
            len(group_out), self._group_index.ctypes.data_as(_LONG_P),
            self._group_bounds.ctypes.data_as(_LONG_P), pointers)
        if taken < 0:
            raise MemoryError("the compiled scan could not allocate its work space")
        return int(taken)


def _load(function: ca.Function) -> object | None:
    name = function.name()
    scan_name = f"{name}_scan"
    source = generated_source(function) + _DRIVER.replace("SCAN", scan_name).replace(
        "STEP", name)
    try:
        lib = compile_library(scan_name, source)
    except (OSError, subprocess.SubprocessError) as exc:
        warnings.warn(f"compiling a scan failed, stepping row by row: {exc}", RuntimeWarning,
                      stacklevel=3)
        return None
    if lib is None:
        return None
    symbol = getattr(ctypes.CDLL(str(lib)), scan_name)
    symbol.restype = ctypes.c_longlong
    symbol.argtypes = [_REAL_P, _REAL_P, _REAL_P, ctypes.c_longlong, ctypes.c_longlong,
                       ctypes.c_longlong, ctypes.c_longlong, ctypes.c_longlong, _LONG_P,
                       ctypes.c_longlong, _REAL_P, ctypes.c_longlong, _LONG_P, _LONG_P,
                       ctypes.POINTER(_REAL_P)]
    return symbol


__all__ = ["CompiledScan"]
