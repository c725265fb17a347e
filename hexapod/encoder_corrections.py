"""What the model file says about the encoder columns, applied at the edge: units, compensation, offsets.

The machine model file may declare what the encoder columns are
(``[actuators]``: absolute strut lengths, length changes from a neutral
length, or encoder counts with a scale and a zero, in any length unit;
:class:`hexapod.actuators.ActuatorConvention`), and may hold, per strut, an encoder compensation
(``[compensation.strutN]``: backlash play and lead-error table, learnt by
``hexapod compensate``) and, from geometric calibration, the struts' length
offsets (``[calibration] length_offsets_m``: anchor-to-anchor length =
encoder + offset, learnt by ``hexapod calibrate``). Both are systematic
corrections of the encoder readings, so they are applied to the recording
before anything else reads it; the estimator then runs unchanged.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np

from estimation.compensation import EncoderCompensation
from hexapod.actuators import ActuatorConvention
from hexapod.correction_tables import (
    actuators_from_table,
    compensations_from_table,
    length_offsets_from_table,
)
from hexapod.io.recording import Recording

if TYPE_CHECKING:
    from hexapod.config import Config


@dataclass(frozen=True, eq=False)
class EncoderCorrections:
    """The encoder corrections of one machine model file.

    Attributes
    ----------
    compensations
        Six :class:`~estimation.compensation.EncoderCompensation`, or None.
    length_offsets_m
        ``(6,)`` added to each (compensated) reading [m].
    actuators
        What the encoder columns are (None: absolute lengths in m), converted
        to lengths before anything else.
    """

    compensations: tuple[EncoderCompensation, ...] | None
    length_offsets_m: np.ndarray
    actuators: ActuatorConvention | None = None

    @classmethod
    def from_config(cls, config: Config) -> EncoderCorrections:
        """The corrections the model file ``config`` holds (checked: errors name the key)."""
        return cls(compensations_from_table(config.compensation),
                   length_offsets_from_table(config.calibration), actuators_from_table(config.actuators))

    @property
    def active(self) -> bool:
        """True when there is something to correct."""
        return (self.compensations is not None or bool(np.any(self.length_offsets_m))
                or self.actuators is not None)

    def describe(self) -> str:
        """One line: what is applied."""
        parts = []
        if self.actuators is not None:
            parts.append(f"readings converted from {self.actuators.kind} ({self.actuators.units})")
        if self.compensations is not None:
            parts.append("encoder compensation (" + ", ".join(
                sorted({c.method for c in self.compensations})) + ")")
        if np.any(self.length_offsets_m):
            parts.append(f"length offsets up to {np.abs(self.length_offsets_m).max() * 1e6:.1f} um")
        return " and ".join(parts) if parts else "none"

    @classmethod
    def none(cls) -> EncoderCorrections:
        """Nothing to correct: absolute lengths in m, no compensation, no offsets."""
        return cls(None, np.zeros(6), None)

    def step(self, nut: np.ndarray | None, encoders: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """One sample ``(6,)`` corrected as :meth:`apply` corrects a recording: ``(nut, lengths)``.

        ``nut`` ``(6,)`` is the backlash plays' state after the previous
        sample (None at the first: the plays start centred, so until a strut's
        play is first taken up its reading may be off by up to half the play,
        where :meth:`apply` looks ahead to the first motion). Returns the new
        state and the corrected lengths [m].
        """
        lengths = encoders if self.actuators is None else self.actuators.to_lengths(encoders)
        if self.compensations is None:
            return np.zeros(6) if nut is None else nut, lengths + self.length_offsets_m
        half = np.array([0.5 * c.backlash_m for c in self.compensations])
        previous = lengths if nut is None else nut
        nut = np.minimum(np.maximum(previous, lengths - half), lengths + half)
        lead = np.array([float(c.lead_correction(np.array([lengths[i]]))[0])
                         for i, c in enumerate(self.compensations)])
        return nut, nut + lead + self.length_offsets_m

    def apply(self, recording: Recording) -> Recording:
        """``recording`` with its encoders compensated and offset (itself if nothing applies)."""
        if not self.active:
            return recording
        from hexapod.compensation import compensate_recording

        if self.actuators is not None:
            recording = replace(recording, encoders=self.actuators.to_lengths(recording.encoders))
        out = recording if self.compensations is None else compensate_recording(
            recording, self.compensations)
        return replace(out, encoders=out.encoders + self.length_offsets_m)


__all__ = ["EncoderCorrections"]
