"""Encoder compensation of one strut: backlash and screw lead error, learned from data.

:class:`EncoderCompensation` maps encoder readings to the nut position
(:meth:`~EncoderCompensation.apply`) and reads/writes the model file's
``[compensation.strutN]`` table; :func:`fit_with_reference` learns it from a
commissioning run with a reference (laser, reference poses through IK);
:func:`fit_backlash_from_accelerometer` learns the play alone, without a
reference, from what the strut-end accelerometer sees at reversals.
"""

from estimation.compensation.model import EncoderCompensation, periodic_basis, play_operator
from estimation.compensation.reference_fit import CompensationFit, fit_with_reference
from estimation.compensation.reversal_fit import (
    BacklashFit,
    fit_backlash_from_accelerometer,
    reversal_indices,
)

__all__ = [
    "BacklashFit",
    "CompensationFit",
    "EncoderCompensation",
    "fit_backlash_from_accelerometer",
    "fit_with_reference",
    "periodic_basis",
    "play_operator",
    "reversal_indices",
]
