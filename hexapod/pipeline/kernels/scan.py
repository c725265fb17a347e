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
bit: only the loop moved from Python to C (:mod:`kinematics.compiled_scan`). The scan works on the
:class:`CompiledStep`'s own buffers, so the state it leaves is the state a
streaming step would go on from.
"""

from __future__ import annotations

import numpy as np

from hexapod.pipeline.kernels.compiled_step import CompiledStep
from hexapod.pipeline.kernels.step_function import step_function
from kinematics import compiled_scan

#: Output fields a scan keeps per sample: what a trajectory and the monitor need.
CAUSAL_FIELDS = ("pose", "cov", "length_cov", "nis", "kappa", "y", "S_diag", "lengths")
#: And the filter history the smoother needs.
HISTORY_FIELDS = ("x_prior", "P_prior", "x", "P")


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
        outputs = kernel.layout.outputs
        index, self.fields = [], {}
        for name in CAUSAL_FIELDS:
            a, b = outputs[name]
            self.fields[name] = (len(index), len(index) + b - a)
            index.extend(range(a, b))
        self.width = len(index)
        #: The history's fields, each written straight to an array of its own.
        self.history = HISTORY_FIELDS if history else ()
        groups = tuple(np.arange(*outputs[name]) for name in self.history)
        a, b = kernel.layout.inputs["enc"]
        assert kernel.layout.inputs["acc"] == (b, b + 6)
        assert kernel.layout.inputs["acc_raw"] == (b + 6, b + 12)
        self._scan = compiled_scan.CompiledScan(
            step_function(anchors, kernel.mode, kernel.n, kernel.pattern),  # type: ignore[arg-type]
            n_state=kernel.layout.n_state, seq_offset=a, n_seq=18,
            ok_index=outputs["ok"][0], keep=np.array(index), groups=groups)

    @property
    def available(self) -> bool:
        """False when the scan could not be compiled (the caller steps one sample at a time)."""
        return self._scan.available

    def __call__(self, readings: np.ndarray, out: np.ndarray,
                 history: tuple[np.ndarray, ...] = ()) -> int:
        """Run the step over ``readings`` ``(m, 18)`` (encoders, accelerations, raw accelerations).

        Rows of ``out`` ``(≥ m, width)`` receive the kept fields, and the
        arrays ``history`` (one per :attr:`history` field, C-contiguous,
        ``m`` rows from their start) the filter history. Returns the number of
        samples taken: the scan stops before the first sample outside the
        common case, the kernel's input state that after the last one taken.
        """
        return self._scan(self.kernel.u, self.kernel.y, readings, out, history)


__all__ = ["CAUSAL_FIELDS", "HISTORY_FIELDS", "CompiledScan"]
