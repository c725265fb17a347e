"""What identification found about one strut, and its machine-file table.

:meth:`StrutIdentification.to_dict` gives plain TOML types (floats, ints,
strings, bools, lists of floats, tables) for one ``[identification.strutN]``
table; :meth:`StrutIdentification.from_dict` reads it back and names the bad
key (``where.key``) in a :class:`~estimation.errors.ConfigError`.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

from estimation.errors import ConfigError
from estimation.filters.models import StrutModelSpec
from estimation.identification.frequency import FrequencyResponse
from estimation.identification.lead_error import LeadErrorFit

__all__ = ["ParameterEstimate", "StrutIdentification"]


@dataclass(frozen=True)
class ParameterEstimate:
    """One identified quantity.

    Attributes
    ----------
    value
        Estimate in the SI unit of the :class:`StrutModelSpec` field (or of
        ``bias_m_s2`` [m/s²], ``scale_factor`` [-]).
    std
        Its standard deviation, same unit (``inf`` when the data do not
        constrain it).
    identified
        False when the value is a prior kept because the data could not tell.
    note
        Where the value comes from, in a few words.
    """

    value: float
    std: float
    identified: bool
    note: str = ""

    def to_dict(self) -> dict[str, Any]:
        """``{"value", "std", "identified", "note"}`` in plain types."""
        return {"value": float(self.value), "std": float(self.std),
                "identified": bool(self.identified), "note": str(self.note)}

    @classmethod
    def from_dict(cls, data: Mapping, *, where: str) -> ParameterEstimate:
        """Read :meth:`to_dict`'s table; ConfigError names ``where.key``."""
        _table(data, where)
        return cls(value=_float(data, "value", where), std=_float(data, "std", where),
                   identified=_bool(data, "identified", where),
                   note=_str(data, "note", where, default=""))


@dataclass(frozen=True)
class StrutIdentification:
    """One strut's identified model, its uncertainties and the data for the report.

    Attributes
    ----------
    spec
        The model to run: identified values, the conservative prior elsewhere.
    parameters
        Per :class:`StrutModelSpec` field, plus ``"bias_m_s2"`` and ``"scale_factor"``.
    excited
        False when the recording did not excite the mode (no motion, no mode
        energy); ``spec`` is then the conservative one.
    message
        One line a user reads.
    frf
        Measured and fitted frequency response.
    nis_before, nis_after
        Mean NIS of the accelerometer channel over in-motion samples, with the
        prior (or conservative) model and with ``spec`` (χ² 1 dof: 1 is consistent).
    dt
        Sample period [s].
    n_samples
        Samples of the recording.
    source
        Where the recording came from (a file name), if the caller says.
    lead
        The screw's periodic lead error learnt from the accelerometer
        (:class:`~estimation.identification.lead_error.LeadErrorFit`), or None when
        the screw's lead was not given (reported; the model above does not use it).
    """

    spec: StrutModelSpec
    parameters: Mapping[str, ParameterEstimate]
    excited: bool
    message: str
    frf: FrequencyResponse
    nis_before: float
    nis_after: float
    dt: float
    n_samples: int
    source: str = field(default="")
    lead: LeadErrorFit | None = field(default=None)

    def to_dict(self, *, include_frf: bool = True) -> dict[str, Any]:
        """Plain TOML types for one ``[identification.strutN]`` table.

        ``include_frf=False`` leaves out the frequency response (a few hundred
        numbers per list), for a machine file that keeps only the model.
        """
        frf = self.frf
        out = {
            "excited": bool(self.excited), "message": self.message, "source": self.source,
            "dt": float(self.dt), "n_samples": int(self.n_samples),
            "nis_before": float(self.nis_before), "nis_after": float(self.nis_after),
            "spec": {f.name: getattr(self.spec, f.name) if f.type in (int, "int")
                     else float(getattr(self.spec, f.name)) for f in fields(self.spec)},
            "parameters": {k: v.to_dict() for k, v in self.parameters.items()},
        }
        if self.lead is not None:
            out["lead_error"] = {"accepted": bool(self.lead.accepted),
                                 "coefficients_m": _floats(np.asarray(self.lead.coefficients_m)),
                                 "screw_lead_m": float(self.lead.screw_lead_m),
                                 "held_out_gain": _floats(np.asarray(self.lead.held_out_gain)),
                                 "reason": self.lead.reason}
        if include_frf:
            out["frf"] = {"freq_hz": _floats(frf.freq_hz),
                          "measured_re": _floats(frf.measured.real),
                          "measured_im": _floats(frf.measured.imag),
                          "coherence": _floats(frf.coherence),
                          "fitted_re": _floats(frf.fitted.real),
                          "fitted_im": _floats(frf.fitted.imag)}
        return out

    @classmethod
    def from_dict(cls, data: Mapping, *, where: str) -> StrutIdentification:
        """Read :meth:`to_dict`'s table; a bad or missing key raises ConfigError naming ``where.key``.

        Without a ``frf`` table the frequency response is empty (``(0,)`` arrays).
        """
        _table(data, where)
        spec_data = _sub(data, "spec", where)
        known = {f.name for f in fields(StrutModelSpec)}
        unknown = sorted(set(spec_data) - known)
        if unknown:
            raise ConfigError(f"{where}.spec.{unknown[0]}: unknown field; expected one of "
                              f"{sorted(known)}")
        integral = {f.name for f in fields(StrutModelSpec) if f.type in (int, "int")}
        values: dict[str, Any] = {k: _float(spec_data, k, f"{where}.spec") for k in spec_data}
        for k in integral & set(values):
            if values[k] != int(values[k]):
                raise ConfigError(f"{where}.spec.{k}: {values[k]!r}; expected an integer")
            values[k] = int(values[k])
        try:
            spec = StrutModelSpec(**values)
        except ConfigError as exc:
            raise ConfigError(f"{where}.spec: {exc}") from exc
        params_data = _sub(data, "parameters", where)
        parameters = {k: ParameterEstimate.from_dict(_sub(params_data, k, f"{where}.parameters"),
                                                     where=f"{where}.parameters.{k}")
                      for k in params_data}
        frf_data = _sub(data, "frf", where) if "frf" in data else {
            k: [] for k in ("freq_hz", "measured_re", "measured_im", "coherence", "fitted_re",
                            "fitted_im")}
        w = f"{where}.frf"
        arrays = {k: _float_list(frf_data, k, w) for k in
                  ("freq_hz", "measured_re", "measured_im", "coherence", "fitted_re", "fitted_im")}
        n = arrays["freq_hz"].size
        for k, a in arrays.items():
            if a.size != n:
                raise ConfigError(f"{w}.{k}: {a.size} values; expected {n} like {w}.freq_hz")
        frf = FrequencyResponse(arrays["freq_hz"], arrays["measured_re"] + 1j * arrays["measured_im"],
                                arrays["coherence"], arrays["fitted_re"] + 1j * arrays["fitted_im"])
        n_samples = data.get("n_samples")
        if isinstance(n_samples, bool) or not isinstance(n_samples, int) or n_samples < 1:
            raise ConfigError(f"{where}.n_samples: {n_samples!r}; expected an integer >= 1")
        dt = _float(data, "dt", where)
        if not dt > 0:
            raise ConfigError(f"{where}.dt: {dt!r}; expected a period > 0 s")
        return cls(spec=spec, parameters=parameters, excited=_bool(data, "excited", where),
                   message=_str(data, "message", where), frf=frf,
                   nis_before=_float(data, "nis_before", where),
                   nis_after=_float(data, "nis_after", where), dt=dt, n_samples=n_samples,
                   source=_str(data, "source", where, default=""))


def _floats(a: np.ndarray) -> list[float]:
    return [float(v) for v in np.asarray(a, dtype=float)]


def _table(data: object, where: str) -> None:
    if not isinstance(data, Mapping):
        raise ConfigError(f"{where}: {type(data).__name__}; expected a table")


def _sub(data: Mapping, key: str, where: str) -> Mapping:
    if key not in data:
        raise ConfigError(f"{where}.{key}: missing; expected a table")
    _table(data[key], f"{where}.{key}")
    return data[key]


def _float(data: Mapping, key: str, where: str) -> float:
    value = data.get(key)
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"{where}.{key}: {value!r}; expected a number")
    return float(value)


def _bool(data: Mapping, key: str, where: str) -> bool:
    value = data.get(key)
    if not isinstance(value, bool):
        raise ConfigError(f"{where}.{key}: {value!r}; expected true or false")
    return value


def _str(data: Mapping, key: str, where: str, *, default: str | None = None) -> str:
    value = data.get(key, default)
    if not isinstance(value, str):
        raise ConfigError(f"{where}.{key}: {value!r}; expected a string")
    return value


def _float_list(data: Mapping, key: str, where: str) -> np.ndarray:
    value = data.get(key)
    if not isinstance(value, list) or any(isinstance(v, bool) or not isinstance(v, (int, float))
                                          for v in value):
        raise ConfigError(f"{where}.{key}: {type(value).__name__}; expected a list of numbers")
    return np.asarray(value, dtype=float)
