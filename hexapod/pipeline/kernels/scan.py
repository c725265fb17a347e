"""The compiled step run over many samples in one call: the batch scan's inner loop.

:class:`~hexapod.pipeline.kernels.compiled_step.CompiledStep` costs one Python
call per sample (a few µs of conversions around a few µs of arithmetic). A
recording's samples are all known in advance, so the scan calls the same
generated step function from a small C loop compiled beside it:

* for each sample, the encoder and accelerometer readings are copied into the
  step's input vector, the step is evaluated, and the loop stops at the first
  sample outside the common case (``ok`` = 0: a gate exceeded, a saturated
  reading, FK not converged, ...), leaving the state of the sample before it;
* otherwise the output state becomes the next input state (the two vectors
  share their layout, :class:`~hexapod.pipeline.kernels.step_function.StepLayout`)
  and the chosen output fields of the sample are stored in one row.

The step's numbers are therefore those of the streaming compiled step, bit for
bit: only the loop moved from Python to C. The scan works on the
:class:`CompiledStep`'s own buffers, so the state it leaves is the state a
streaming step would go on from.
"""

from __future__ import annotations

import ctypes
import subprocess
import warnings

import numpy as np

from hexapod.pipeline.kernels.compiled_step import CompiledStep
from hexapod.pipeline.kernels.step_function import step_function
from kinematics.forward_codegen import compile_library, generated_source

#: Output fields a scan keeps per sample: what a trajectory and the monitor need.
CAUSAL_FIELDS = ("pose", "cov", "length_cov", "nis", "kappa", "y", "S_diag", "lengths")
#: And the filter history the smoother needs.
HISTORY_FIELDS = ("x_prior", "P_prior", "x", "P")

_DRIVER = """
#include <stdlib.h>
#include <string.h>

/* Run STEP over n samples: see hexapod.pipeline.kernels.scan. Returns the samples taken. */
CASADI_SYMBOL_EXPORT long long SCAN(casadi_real* u, casadi_real* y, const casadi_real* seq,
        long long n, long long n_seq, long long seq_offset, long long n_state,
        long long ok_index, const long long* keep, long long n_keep, casadi_real* out) {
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
    }
    free(arg); free(res); free(iw); free(w);
    return j;
}
"""

_LONG_P = ctypes.POINTER(ctypes.c_longlong)
_REAL_P = ctypes.POINTER(ctypes.c_double)

#: Loaded scan libraries of this process, keyed by the step function's name.
_LOADED: dict[str, object] = {}


def _scan_symbol(kernel: CompiledStep, anchors: object) -> object | None:
    """The C ``SCAN`` function of ``kernel``'s step (compiled once per machine), or None."""
    function = step_function(anchors, kernel.mode, kernel.n, kernel.pattern)
    name = function.name()
    if name in _LOADED:
        return _LOADED[name]
    scan_name = f"{name}_scan"
    source = generated_source(function) + _DRIVER.replace("SCAN", scan_name).replace(
        "STEP", name)
    try:
        lib = compile_library(scan_name, source)
    except (OSError, subprocess.SubprocessError) as exc:
        warnings.warn(f"compiling the batch scan failed, stepping sample by sample: {exc}",
                      RuntimeWarning, stacklevel=3)
        lib = None
    symbol = None
    if lib is not None:
        symbol = getattr(ctypes.CDLL(str(lib)), scan_name)
        symbol.restype = ctypes.c_longlong
        symbol.argtypes = [_REAL_P, _REAL_P, _REAL_P, ctypes.c_longlong, ctypes.c_longlong,
                           ctypes.c_longlong, ctypes.c_longlong, ctypes.c_longlong, _LONG_P,
                           ctypes.c_longlong, _REAL_P]
    _LOADED[name] = symbol
    return symbol


class CompiledScan:
    """The scan over one :class:`CompiledStep`'s buffers.

    Parameters
    ----------
    kernel
        The estimator's compiled step (its parameters loaded by the caller).
    anchors
        The solver's :class:`kinematics.model_anchors.ModelAnchors` the kernel was built on.
    history
        Keep the filter's priors and posteriors of every sample too (for the smoother).

    Attributes
    ----------
    fields
        ``{name: (start, stop)}`` of the kept output fields within a row.
    width
        Length of a row.
    """

    def __init__(self, kernel: CompiledStep, anchors: object, *, history: bool = False) -> None:
        self.kernel = kernel
        self._symbol = _scan_symbol(kernel, anchors)
        outputs = kernel.layout.outputs
        names = CAUSAL_FIELDS + (HISTORY_FIELDS if history else ())
        index, self.fields = [], {}
        for name in names:
            a, b = outputs[name]
            self.fields[name] = (len(index), len(index) + b - a)
            index.extend(range(a, b))
        self._keep = np.array(index, dtype=np.int64)
        self.width = len(index)
        a, b = kernel.layout.inputs["enc"]
        self._seq_offset = a
        assert kernel.layout.inputs["acc"] == (b, b + 6)
        assert kernel.layout.inputs["acc_raw"] == (b + 6, b + 12)
        self._ok = kernel.layout.outputs["ok"][0]

    @property
    def available(self) -> bool:
        """False when the scan could not be compiled (the caller steps one sample at a time)."""
        return self._symbol is not None

    def __call__(self, readings: np.ndarray, out: np.ndarray) -> int:
        """Run the step over ``readings`` ``(m, 18)`` (encoders, accelerations, raw accelerations).

        Rows of ``out`` ``(≥ m, width)`` receive the kept fields. Returns the
        number of samples taken: the scan stops before the first sample
        outside the common case, the kernel's input state that after the last
        one taken.
        """
        readings = np.ascontiguousarray(readings, dtype=float)
        assert out.flags.c_contiguous and out.shape[1] == self.width and out.shape[0] >= len(readings)
        k = self.kernel
        taken = self._symbol(  # type: ignore[misc]
            k.u.ctypes.data_as(_REAL_P), k.y.ctypes.data_as(_REAL_P),
            readings.ctypes.data_as(_REAL_P), len(readings), readings.shape[1], self._seq_offset,
            k.layout.n_state, self._ok, self._keep.ctypes.data_as(_LONG_P), self.width,
            out.ctypes.data_as(_REAL_P))
        if taken < 0:
            raise MemoryError("the batch scan could not allocate its work space")
        return int(taken)


__all__ = ["CAUSAL_FIELDS", "HISTORY_FIELDS", "CompiledScan"]
