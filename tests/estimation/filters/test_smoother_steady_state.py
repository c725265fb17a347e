"""RTS smoother against filterpy; steady-state gain against the covariance recursion."""

from __future__ import annotations

import numpy as np
import pytest

from estimation.errors import DataError
from estimation.filters import (
    StrutModelSpec,
    covariance_pass,
    paper_model,
    rts_smooth,
    run_filter,
    run_steady_state,
    steady_state,
    strut_model,
)
from tests.reference_filters import reference_smoother


@pytest.mark.parametrize("which", ["paper", "strut"])
def test_smoother_matches_filterpy(which: str) -> None:
    rng = np.random.default_rng(10)
    if which == "paper":
        model = paper_model(1e-3, 1.0, 1e-12, r_accel=1e-2)
        P0 = np.diag([1e-12, 1e-6, 1e-2])
    else:
        model = strut_model(StrutModelSpec(), 1e-3)
        P0 = np.diag([1e-12, 1e-6, 1e-2, 1e-11, 1e-6, 1e-12, 1e-8, 1e-4])
    z = rng.standard_normal((300, 2)) * [1e-6, 1e-2]
    x0 = np.zeros(model.dim_x)
    x, P = rts_smooth(model, run_filter(model, z, x0, P0))
    x_ref, P_ref = reference_smoother(model, z, x0, P0)
    scale_x = np.abs(x_ref).max(axis=0)
    scale_P = np.abs(P_ref).max(axis=0)
    assert (np.abs(x - x_ref) / scale_x).max() < 1e-9
    assert (np.abs(P - P_ref) / scale_P).max() < 1e-9


def test_smoother_is_batched() -> None:
    rng = np.random.default_rng(11)
    model = paper_model(1e-3, 1.0, 1e-12)
    z = rng.standard_normal((3, 100)) * 1e-6
    x, _ = rts_smooth(model, run_filter(model, z, np.zeros(3), np.eye(3) * 1e-4))
    x1, _ = rts_smooth(model, run_filter(model, z[1], np.zeros(3), np.eye(3) * 1e-4))
    np.testing.assert_allclose(x[1], x1, rtol=1e-9, atol=1e-15)


def test_smoother_needs_covariances() -> None:
    model = paper_model(1e-3, 1.0, 1e-12)
    run = run_filter(model, np.zeros(10), np.zeros(3), np.eye(3), keep_covariance=False)
    with pytest.raises(DataError, match="keep_covariance=True"):
        rts_smooth(model, run)


def test_dare_is_the_limit_of_the_recursion() -> None:
    model = paper_model(1e-2, 1.0, 1e-8)
    ss = steady_state(model)
    P_prior, P, _, K = covariance_pass(model, np.eye(3), 3000)
    np.testing.assert_allclose(ss.P, P[-1], rtol=1e-8)
    np.testing.assert_allclose(ss.P_prior, P_prior[-1], rtol=1e-8)
    np.testing.assert_allclose(ss.K, K[-1], rtol=1e-8)


def test_steady_state_filter_equals_full_filter_started_in_steady_state() -> None:
    rng = np.random.default_rng(12)
    model = paper_model(1e-2, 1.0, 1e-8)
    ss = steady_state(model)
    z = np.cumsum(rng.standard_normal((2, 500)), axis=-1) * 1e-4
    full = run_filter(model, z, np.zeros(3), ss.P_prior)
    x = run_steady_state(model, z, np.zeros(3), ss)
    np.testing.assert_allclose(x, full.x, rtol=1e-6, atol=1e-12)


def test_steady_state_rejects_missing_samples() -> None:
    model = paper_model(1e-2, 1.0, 1e-8)
    with pytest.raises(DataError, match="NaN"):
        run_steady_state(model, np.array([0.0, np.nan, 0.0]), np.zeros(3))
