"""The compiled steady-state innovation filter against the project's Kalman filter."""

from __future__ import annotations

import numpy as np
import pytest

from estimation.errors import DataError
from estimation.filters import StrutModelSpec, log_likelihood, run_filter, steady_state, strut_model
from estimation.identification import (
    conservative_spec,
    innovation_log_likelihood,
    steady_innovations,
)


@pytest.mark.parametrize("spec", [StrutModelSpec(),
                                  StrutModelSpec(mode_frequency_hz=120.0, mode_damping=0.01,
                                                 r_accel=1e-3),
                                  conservative_spec(r_encoder=2e-14, r_accel=1e-4)])
def test_innovations_match_the_kalman_filter_started_in_steady_state(spec: StrutModelSpec) -> None:
    rng = np.random.default_rng(3)
    dt = 1e-3
    z = np.cumsum(rng.standard_normal((2000, 2)) * [1e-6, 0.0], axis=0)
    z[:, 1] = rng.standard_normal(2000) * 0.05
    model = strut_model(spec, dt)
    gain = steady_state(model)
    run = run_filter(model, z, np.zeros(8), gain.P_prior)
    inn = steady_innovations(spec, dt, z)
    # Started from the DARE covariance, the full filter's gain is constant, so the
    # two are the same recursion; only rounding (relative 1e-9 of the signal) differs.
    for ch in range(2):
        assert np.max(np.abs(inn.e[:, ch] - run.y[:, ch])) < 1e-6 * np.std(run.y[:, ch])
    assert innovation_log_likelihood(spec, dt, z) == pytest.approx(float(log_likelihood(run)),
                                                                   rel=1e-9)


def test_innovations_reject_bad_measurements() -> None:
    z = np.zeros((100, 2))
    z[5, 1] = np.nan
    with pytest.raises(DataError, match="non-finite"):
        steady_innovations(StrutModelSpec(), 1e-3, z)
    with pytest.raises(DataError, match=r"\(N, 2\)"):
        steady_innovations(StrutModelSpec(), 1e-3, np.zeros((100, 3)))
