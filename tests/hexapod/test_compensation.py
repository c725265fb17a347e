"""Six-strut compensation: learned on a randomised twin's commissioning run, it improves FK."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from estimation.compensation import EncoderCompensation
from estimation.errors import DataError
from hexapod.compensation import compensate_recording, learn_compensation, reference_lengths
from hexapod.pipeline import encoder_only_poses
from hexapod.pipeline.accuracy import accuracy
from hexapod.twin.hexapod_twin import HexapodTwinSpec, simulate_hexapod
from kinematics.forward import ForwardSolver


def _random_twin(seed: int) -> HexapodTwinSpec:
    rng = np.random.default_rng(seed)
    base = HexapodTwinSpec()
    struts = tuple(
        replace(s, backlash_m=float(rng.uniform(2e-6, 20e-6)),
                encoder=replace(s.encoder, lead_error_amplitude_m=float(rng.uniform(1e-6, 6e-6)),
                                lead_error_phase_rad=float(rng.uniform(0, 2 * np.pi))))
        for s in base.struts)
    return replace(base, struts=struts)


@pytest.fixture(scope="module")
def twin(hexapod):
    spec = _random_twin(11)
    solver = ForwardSolver.from_model(hexapod.model, home=hexapod.geometry.home_pose)
    commissioning = simulate_hexapod(hexapod, "moves", spec, seed=1, solver=solver)
    evaluation = simulate_hexapod(hexapod, "circle", spec, seed=2, solver=solver)
    return spec, solver, commissioning, evaluation


def test_reference_poses_become_the_true_lengths_by_ik(hexapod, twin):
    _, _, commissioning, _ = twin
    lengths = reference_lengths(commissioning.recording, hexapod)
    np.testing.assert_allclose(lengths, commissioning.lengths, atol=1e-9)


def test_learned_compensation_finds_the_twin_and_improves_fk(hexapod, twin):
    spec, solver, commissioning, evaluation = twin
    comps = learn_compensation(commissioning.recording, hexapod)
    for comp, strut in zip(comps, spec.struts, strict=True):
        assert comp.backlash_m == pytest.approx(strut.backlash_m, abs=0.5e-6)
        assert comp.lead_amplitudes_m[0] == pytest.approx(strut.encoder.lead_error_amplitude_m,
                                                          abs=0.5e-6)
        assert comp.source == "simulation"
    rec = evaluation.recording
    raw = accuracy(encoder_only_poses(hexapod, rec, solver), evaluation.tcp_poses, skip=200)
    fixed = accuracy(encoder_only_poses(hexapod, compensate_recording(rec, comps), solver),
                     evaluation.tcp_poses, skip=200)
    # What is left is mostly the structural deflection, which only fusion removes
    # (benchmarks/results/compensation.md: 0.47x / 0.33x on a randomised twin).
    assert fixed.position_rms_um < 0.75 * raw.position_rms_um
    assert fixed.orientation_rms_urad < 0.5 * raw.orientation_rms_urad


def test_reference_with_nan_or_wrong_shape_is_a_data_error(hexapod, twin):
    _, _, commissioning, _ = twin
    rec = commissioning.recording.slice(0, 50)
    bad = commissioning.lengths[:50].copy()
    bad[7, 2] = np.nan
    with pytest.raises(DataError, match=r"reference\[7, 2\]"):
        learn_compensation(rec, hexapod, reference=bad)
    with pytest.raises(DataError, match=r"reference: shape \(49, 6\)"):
        learn_compensation(rec, hexapod, reference=commissioning.lengths[:49])
    no_ref = replace(rec, reference=None)
    with pytest.raises(DataError, match="reference: none given"):
        learn_compensation(no_ref, hexapod)


def test_compensate_recording_needs_six(twin):
    _, _, _, evaluation = twin
    with pytest.raises(DataError, match="compensations: 5 items"):
        compensate_recording(evaluation.recording, (EncoderCompensation(),) * 5)


def test_remaining_nut_std_is_the_largest_strut_residual_and_play_uncertainty() -> None:
    from estimation.compensation import EncoderCompensation
    from hexapod.compensation import remaining_nut_std

    comps = [EncoderCompensation(backlash_m=8e-6, backlash_std_m=0.3e-6, backlash_identified=True,
                                 residual_rms_m=r, method="reference") for r in
             (0.4e-6, 0.9e-6, 0.2e-6, 0.5e-6, 0.6e-6, 0.1e-6)]
    assert remaining_nut_std(comps) == pytest.approx(np.hypot(0.9e-6, 0.3e-6))


def test_a_recording_too_short_to_learn_from_is_one_error(hexapod, twin):
    _, _, commissioning, _ = twin
    short = commissioning.recording.slice(0, 20)
    with pytest.raises(DataError, match="20 samples; expected at least"):
        learn_compensation(short, hexapod)
