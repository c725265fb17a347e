"""The identification table of the machine file: round trip and errors naming the key."""

from __future__ import annotations

import numpy as np
import pytest
import tomli_w
import tomllib

from estimation.errors import ConfigError
from estimation.filters import StrutModelSpec
from estimation.identification import (
    FrequencyResponse,
    ParameterEstimate,
    StrutIdentification,
    format_identification,
    plot_identification,
    transmissibility,
)


def _result(excited: bool = True) -> StrutIdentification:
    rng = np.random.default_rng(2)
    f = np.linspace(0.0, 450.0, 451)
    measured = transmissibility(f, 61.0, 0.02) * (1 + 0.05 * rng.standard_normal(f.size))
    frf = FrequencyResponse(f, measured, rng.uniform(0, 1, f.size), transmissibility(f, 60.0, 0.02))
    spec = StrutModelSpec(mode_frequency_hz=60.0, mode_damping=0.02, r_accel=2e-4)
    params = {"mode_frequency_hz": ParameterEstimate(60.0, 0.3, True, "likelihood fit"),
              "mode_damping": ParameterEstimate(0.02, 0.004, True, "likelihood fit"),
              "q_mode": ParameterEstimate(1e-5, np.inf, False, "flat likelihood"),
              "bias_m_s2": ParameterEstimate(0.0098, 1e-4, True, "first rest"),
              "scale_factor": ParameterEstimate(1.005, 0.003, True, "regression")}
    return StrutIdentification(spec=spec, parameters=params, excited=excited,
                               message="mode 60 Hz", frf=frf, nis_before=3.2, nis_after=1.01,
                               dt=1e-3, n_samples=4500, source="run1.csv")


def test_round_trip_through_toml() -> None:
    ident = _result()
    text = tomli_w.dumps({"identification": {"strut1": ident.to_dict()}})
    back = StrutIdentification.from_dict(tomllib.loads(text)["identification"]["strut1"],
                                         where="identification.strut1")
    assert back.spec == ident.spec
    assert back.parameters == ident.parameters
    assert (back.excited, back.message, back.source) == (True, "mode 60 Hz", "run1.csv")
    assert (back.nis_before, back.nis_after, back.dt, back.n_samples) == (3.2, 1.01, 1e-3, 4500)
    np.testing.assert_array_equal(back.frf.measured, ident.frf.measured)
    np.testing.assert_array_equal(back.frf.fitted, ident.frf.fitted)
    np.testing.assert_array_equal(back.frf.coherence, ident.frf.coherence)


def test_round_trip_without_the_frequency_response() -> None:
    ident = _result()
    back = StrutIdentification.from_dict(ident.to_dict(include_frf=False), where="ident")
    assert back.spec == ident.spec and back.parameters == ident.parameters
    assert back.frf.freq_hz.shape == (0,) and back.frf.measured.shape == (0,)


@pytest.mark.parametrize(("edit", "message"), [
    (lambda d: d["spec"].update(mode_frequency_hz="fast"), r"strut1\.spec\.mode_frequency_hz"),
    (lambda d: d["spec"].update(mode_frequency_hz=-3.0), r"strut1\.spec: StrutModelSpec\.mode_freq"),
    (lambda d: d["spec"].update(colour=1.0), r"strut1\.spec\.colour: unknown field"),
    (lambda d: d["parameters"]["mode_damping"].pop("std"), r"parameters\.mode_damping\.std"),
    (lambda d: d["frf"].update(coherence=[0.5]), r"strut1\.frf\.coherence: 1 values"),
    (lambda d: d.update(excited="yes"), r"strut1\.excited: 'yes'; expected true or false"),
    (lambda d: d.update(frf=[1.0]), r"strut1\.frf: list; expected a table"),
])
def test_from_dict_names_the_bad_key(edit, message: str) -> None:
    data = _result().to_dict()
    edit(data)
    with pytest.raises(ConfigError, match=message):
        StrutIdentification.from_dict(data, where="identification.strut1")


def test_report_table_and_figure(tmp_path) -> None:
    results = [_result(), _result(excited=False)]
    text = format_identification(results, names=["leg1", "leg2"])
    assert "leg1" in text and "60 +- 0.3" in text and "NOT identified" in text
    path = plot_identification(results, tmp_path / "ident.png")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
