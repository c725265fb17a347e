"""Batched filter against the filterpy reference; masks and gate."""

from __future__ import annotations

import numpy as np
import pytest

from estimation.errors import DataError
from estimation.filters import StrutModelSpec, paper_model, run_filter, strut_model, update
from tests.reference_filters import reference_filter

P0_STRUT = np.diag([1e-12, 1e-6, 1e-2, 1e-11, 1e-6, 1e-12, 1e-8, 1e-4])


def _data(rng: np.random.Generator, shape: tuple[int, ...]) -> np.ndarray:
    return rng.standard_normal((*shape, 2)) * [1e-6, 1e-2]


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    # Relative to each component's scale: states span 1e-9 m to 1 m/s².
    return float((np.abs(a - b) / np.abs(b).max(axis=tuple(range(b.ndim - 1)))).max())


@pytest.mark.parametrize("gate", [None, np.inf])
def test_matches_filterpy_to_1e9(gate: float | None) -> None:
    # gate=None takes the shared-covariance fast path, inf the general one.
    rng = np.random.default_rng(0)
    model = strut_model(StrutModelSpec(), 1e-3)
    z = _data(rng, (400,))
    x0 = np.zeros(model.dim_x)
    run = run_filter(model, z, x0, P0_STRUT, gate=gate)
    x_ref, P_ref = reference_filter(model, z, x0, P0_STRUT)
    assert _rel(run.x, x_ref) < 1e-9
    assert _rel(run.P.reshape(400, -1), P_ref.reshape(400, -1)) < 1e-9


def test_paper_model_matches_filterpy() -> None:
    rng = np.random.default_rng(1)
    model = paper_model(1e-3, 1.0, 1e-12)
    z = np.cumsum(rng.standard_normal(300)) * 1e-6
    run = run_filter(model, z, np.zeros(3), np.diag([1e-6, 1e-2, 1.0]))
    x_ref, _ = reference_filter(model, z, np.zeros(3), np.diag([1e-6, 1e-2, 1.0]))
    assert _rel(run.x, x_ref) < 1e-9


def test_batch_equals_each_run() -> None:
    rng = np.random.default_rng(2)
    model = strut_model(StrutModelSpec(), 1e-3)
    z = _data(rng, (2, 3, 200))
    x0 = np.zeros(model.dim_x)
    batched = run_filter(model, z, x0, P0_STRUT)
    for i in range(2):
        for j in range(3):
            one = run_filter(model, z[i, j], x0, P0_STRUT)
            assert _rel(batched.x[i, j], one.x) < 1e-9
    assert batched.x.shape == (2, 3, 200, model.dim_x)


def test_masked_update_equals_update_without_the_channel() -> None:
    rng = np.random.default_rng(3)
    model = strut_model(StrutModelSpec(), 1e-3)
    x = rng.standard_normal(model.dim_x) * 1e-3
    P = P0_STRUT
    z = np.array([1e-5, 0.3])
    x_m, P_m, _, _ = update(x, P, z, model.H, model.R, use=np.array([True, False]))
    x_1, P_1, _, _ = update(x, P, z[:1], model.H[:1], model.R[:1, :1])
    np.testing.assert_allclose(x_m, x_1, rtol=1e-12, atol=1e-20)
    np.testing.assert_allclose(P_m, P_1, rtol=1e-10, atol=1e-24)


def test_nan_sample_is_skipped_and_reported() -> None:
    rng = np.random.default_rng(4)
    model = strut_model(StrutModelSpec(), 1e-3)
    z = _data(rng, (100,))
    z[40, 0] = np.nan
    run = run_filter(model, z, np.zeros(model.dim_x), P0_STRUT)
    assert not run.used[40, 0] and run.used[40, 1]
    assert np.all(np.isfinite(run.x))


def test_gate_rejects_a_1_mm_encoder_spike_and_flags_it() -> None:
    rng = np.random.default_rng(5)
    model = strut_model(StrutModelSpec(), 1e-3)
    z = _data(rng, (300,)) * [0.0, 1e-3]
    z[150, 0] += 1e-3
    clean = run_filter(model, np.delete(z, 150, 0)[:150], np.zeros(model.dim_x), P0_STRUT)
    run = run_filter(model, z, np.zeros(model.dim_x), P0_STRUT, gate=[11.0, np.inf])
    assert run.gated[150, 0] and run.gated.sum() == 1
    # Before the spike, the gated run is the plain run.
    np.testing.assert_allclose(run.x[:150], clean.x, rtol=1e-9, atol=1e-18)
    # After it, the position estimate never jumps towards the spike.
    position = run.x @ model.output("position")
    assert np.abs(position).max() < 1e-5


def test_bad_shapes_raise() -> None:
    model = strut_model(StrutModelSpec(), 1e-3)
    with pytest.raises(DataError, match=r"z: shape \(10, 3\)"):
        run_filter(model, np.zeros((10, 3)), np.zeros(8), P0_STRUT)
    with pytest.raises(DataError, match="x0, P0"):
        run_filter(model, np.zeros((10, 2)), np.zeros(7), P0_STRUT)
    with pytest.raises(DataError, match="non-finite"):
        run_filter(model, np.zeros((10, 2)), np.full(8, np.nan), P0_STRUT)


def test_update_refuses_a_nan_without_a_mask() -> None:
    model = strut_model(StrutModelSpec(), 1e-3)
    with pytest.raises(DataError, match="use=False"):
        update(np.zeros(8), P0_STRUT, np.array([np.nan, 0.0]), model.H, model.R)
