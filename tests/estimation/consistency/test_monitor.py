"""Model-consistency monitor: silent on consistent innovations, raises and de-weights on a
wrong model, relaxes afterwards, and stops an encoder gating cascade; and in ``fuse_strut``
a filter given half or twice the true mode is no worse than the encoder.
"""

from __future__ import annotations

import numpy as np
import pytest

from estimation.consistency.monitor import MonitorSpec, monitor_init, monitor_run, monitor_step
from estimation.errors import ConfigError, DataError
from estimation.filters import FLAGS, StrutModelSpec, fuse_strut
from hexapod.twin.strut_bed import StrutBedSpec, simulate_strut_bed

DT = 1e-3


def _run(spec: MonitorSpec, u: np.ndarray, gate_wanted: np.ndarray | None = None):
    """Feed unit-variance innovations ``u`` ``(N, S, 2)``; return mismatch, factor, no-gate."""
    state = monitor_init(spec, DT, u.shape[1:-1])
    out = []
    for k in range(u.shape[0]):
        wanted = None if gate_wanted is None else gate_wanted[k]
        state, mm, f, ng = monitor_step(spec, state, u[k] ** 2, u[k], np.ones_like(u[k]),
                                        encoder_gate_wanted=wanted)
        out.append((mm, f, ng))
    return tuple(np.array(x) for x in zip(*out, strict=True))


def _ar1(rng: np.random.Generator, shape: tuple[int, ...], rho: float) -> np.ndarray:
    e = rng.standard_normal(shape) * np.sqrt(1 - rho * rho)
    u = np.empty(shape)
    u[0] = rng.standard_normal(shape[1:])
    for k in range(1, shape[0]):
        u[k] = rho * u[k - 1] + e[k]
    return u


@pytest.mark.parametrize("rho", [0.0, 0.8])
def test_consistent_innovations_rarely_raise_a_mismatch(rho):
    # 10 s of six struts' white (rho = 0) or coloured (AR(1), rho = 0.8: a real
    # accelerometer's vibration noise) unit-variance innovations. The bound holds with
    # 99.73 % per independent window (40 windows of 0.25 s per run), and a crossing
    # de-weights for ~0.05 s: expect well under 1 % of samples flagged.
    u = _ar1(np.random.default_rng(1), (10_000, 6, 2), rho)
    mismatch, factor, _ = _run(MonitorSpec(), u)
    assert mismatch.mean() < 0.01
    assert np.all(factor >= 1.0)


def test_inflated_innovations_raise_de_weight_and_relax():
    # Innovations 3x their stated std for 1 s (NIS ~ 9), then consistent again.
    spec = MonitorSpec()
    rng = np.random.default_rng(2)
    u = rng.standard_normal((4000, 2))[:, None, :]
    u[1000:2000] *= 3.0
    mismatch, factor, _ = _run(spec, u)
    onset = int(np.argmax(mismatch[1000:, 0]))
    assert onset < 0.25 * spec.window_s / DT  # within a quarter window
    assert factor[1999, 0] == pytest.approx(spec.max_inflation)
    assert np.all(np.diff(factor[1000 + onset:2000, 0]) >= 0)  # grows while it lasts
    # Relaxes once consistent: the windowed NIS decays from ~9 to its bound (~1) in
    # window_s * ln 9, then the factor falls at relax_per_s (ln 1e4 / 10 = 0.92 s); one
    # more window of slack for the noise of the average.
    back = int(np.argmax(~mismatch[2000:, 0]))
    limit = spec.window_s * np.log(9.0) + np.log(spec.max_inflation) / spec.relax_per_s
    assert 0 < back * DT <= limit + spec.window_s
    assert not mismatch[-1, 0]


def test_encoder_is_not_gated_out_more_than_a_few_samples_in_a_row_during_a_mismatch():
    spec = MonitorSpec(max_encoder_gated=3)
    u = 3.0 * np.random.default_rng(3).standard_normal((600, 1, 2))
    wanted = np.ones((600, 1), dtype=bool)
    mismatch, _, no_gate = _run(spec, u, wanted)
    late = no_gate[mismatch[:, 0], 0]
    # Once mismatched, every 4th wanted gate is overruled: never 4 gates in a row.
    runs = np.diff(np.flatnonzero(np.concatenate([[True], late, [True]])))
    assert late.any() and runs.max() <= spec.max_encoder_gated + 1
    # Without a mismatch the gate is never overruled.
    assert not no_gate[~mismatch[:, 0], 0].any()


def test_bad_spec_and_inputs_raise():
    with pytest.raises(ConfigError, match=r"MonitorSpec\.max_inflation"):
        MonitorSpec(max_inflation=0.5)
    with pytest.raises(ConfigError, match="dt"):
        monitor_init(MonitorSpec(), 1.0)
    state = monitor_init(MonitorSpec(), DT, (6,))
    with pytest.raises(DataError, match=r"expected \(6, 2\)"):
        monitor_step(MonitorSpec(), state, np.ones(2), np.ones(2), np.ones(2))


def _std_vs_laser(position: np.ndarray, laser: np.ndarray) -> float:
    return float(np.std((position - position[0]) - laser))


@pytest.fixture(scope="module")
def mode_runs():
    """Three randomised struts (modes 20-150 Hz, damping 0.01-0.08), filtered with the
    mode half and twice the true one, with and without the monitor."""
    rng = np.random.default_rng(77)
    out = []
    for seed in range(3):
        bed = StrutBedSpec(mode_frequency_hz=float(rng.uniform(20, 150)),
                           mode_damping=float(rng.uniform(0.01, 0.08)))
        run = simulate_strut_bed(bed, seed)
        enc_err = _std_vs_laser(run.encoder, run.laser)
        for scale in (0.5, 2.0):
            spec = StrutModelSpec(mode_frequency_hz=scale * bed.mode_frequency_hz,
                                  mode_damping=bed.mode_damping)
            fused = {m: fuse_strut(run.t, run.encoder, run.accel, spec=spec,
                                   accelerometer=bed.accelerometer, temperature_c=run.temperature,
                                   encoder=bed.encoder, **({} if m else {"monitor": None}))
                     for m in (True, False)}
            out.append((bed.mode_frequency_hz, scale,
                        {m: _std_vs_laser(f.position, run.laser) / enc_err for m, f in fused.items()},
                        fused[True].flags))
    return out


def test_wrong_mode_is_never_worse_than_the_encoder_with_the_monitor(mode_runs):
    for f_hz, scale, ratio, flags in mode_runs:
        assert ratio[True] <= 1.0, (f_hz, scale, ratio)
        flagged = (flags & FLAGS["model_mismatch"]) != 0
        # Flagged whenever the wrong model would have cost accuracy without the monitor.
        if ratio[False] > 1.0:
            assert flagged.any(), (f_hz, scale, ratio)
    # Half the mode is the harmful case: always flagged.
    assert all(((fl & FLAGS["model_mismatch"]) != 0).any() for _, s, _, fl in mode_runs if s == 0.5)


def test_gating_cascade_is_stopped():
    # A motor model that cannot follow the move (jerk density 5000x too small): the gate
    # rejects the encoder, the prediction drifts, the next reading is rejected too, and
    # without the monitor the strut runs away. With it the encoder is taken back after
    # max_encoder_gated rejections and the output leans on the encoder reading.
    bed = StrutBedSpec(mode_frequency_hz=60.0, mode_damping=0.03)
    run = simulate_strut_bed(bed, 1)
    spec = StrutModelSpec(mode_frequency_hz=60.0, mode_damping=0.03, q_jerk=1e-2)
    enc_err = _std_vs_laser(run.encoder, run.laser)
    kw = {"spec": spec, "accelerometer": bed.accelerometer, "encoder": bed.encoder,
          "temperature_c": run.temperature}
    off = fuse_strut(run.t, run.encoder, run.accel, monitor=None, **kw)
    on = fuse_strut(run.t, run.encoder, run.accel, **kw)
    assert _std_vs_laser(off.position, run.laser) > 100 * enc_err
    # 1 %: before the monitor's first decision the lagging filter may cost < 1 µm at rest.
    assert _std_vs_laser(on.position, run.laser) <= 1.01 * enc_err
    assert (on.flags & FLAGS["model_mismatch"]).any()
    overridden = np.flatnonzero(on.flags & FLAGS["encoder_gate_overridden"])
    assert overridden.size > 10
    # From the first overrule to the last, never more than max_encoder_gated in a row.
    gated = (on.flags & FLAGS["encoder_gated"])[overridden[0]:overridden[-1]] != 0
    runs = np.diff(np.flatnonzero(np.concatenate([[True], ~gated, [True]]))) - 1
    assert runs.max() <= MonitorSpec().max_encoder_gated


def test_monitor_run_equals_steps_up_to_the_first_inconsistent_sample() -> None:
    spec = MonitorSpec(whiteness_limit=0.5)
    rng = np.random.default_rng(4)
    state = monitor_init(spec, 0.02, (6,))
    S = np.full((6, 2), 2.0)
    # 200 consistent samples, then strut 4's accelerometer 3x its stated spread.
    y = rng.standard_normal((300, 6, 2)) * np.sqrt(S)
    y[200:, 3, 1] *= 3.0
    stepped, first_step = state, None
    for j in range(300):
        stepped_next, mismatch, _, _ = monitor_step(spec, stepped, y[j] ** 2 / S, y[j], S)
        if mismatch.any():
            first_step = j
            break
        stepped = stepped_next
    assert first_step is not None and first_step >= 200
    run, first = monitor_run(spec, state, y ** 2 / S, y, np.broadcast_to(S, y.shape))
    assert first == first_step
    for name in ("mean_u2", "mean_lag", "history", "log_factor"):
        np.testing.assert_array_equal(getattr(run, name), getattr(stepped, name))
