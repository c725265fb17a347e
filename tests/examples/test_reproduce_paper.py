"""CI runs the paper example in its quick mode and checks its table."""

from __future__ import annotations

import json
from pathlib import Path


def test_reproduce_paper_quick(tmp_path: Path, run_example) -> None:  # type: ignore[no-untyped-def]
    out = tmp_path / "table.json"
    done = run_example("reproduce_paper.py", "--runs", "1", "--out", out)
    assert "encoder alone" in done.out and "project smoother" in done.out
    table = json.loads(out.read_text())
    pos = table["position_std_m"]
    # The paper's ordering: raw >= FIR > velocity-corrected > paper KF > encoder alone,
    # and the project's filter below the encoder. A zero-phase FIR barely changes a
    # drift that grows as t², hence the 1 % allowance between the first two.
    assert pos["FIR-filtered"] <= 1.01 * pos["raw accelerometer"]
    for step in ("velocity-corrected", "velocity-corrected, every rest"):
        assert pos["FIR-filtered"] > pos[step] > pos["paper KF"]
    # Set up as the paper states (R = one count's rounding variance, Q = 1.0² per
    # step), its filter follows the encoder: within 1 % of it, not 4× above.
    assert abs(pos["paper KF"] / pos["encoder alone"] - 1.0) < 0.01
    # With R = the encoder's whole error the paper's direction shows: fused worse
    # than the encoder, pre-corrected data better than raw.
    assert (pos["paper KF, R from encoder-alone error"]
            > pos["paper KF, pre-corrected, R from encoder-alone error"]
            > 1.1 * pos["encoder alone"])
    assert pos["project filter"] < 0.7 * pos["encoder alone"]
    assert 10e-6 < pos["encoder alone"] < 100e-6
    nis = table["nis_fraction_outside_95"]
    # The paper's own Q: 3 of 1149 outside for 1.0², about 90 % for 0.01².
    assert nis["paper's Q = 1^2 (m/s^2)^2 per step"] < 0.02
    assert nis["paper's Q = 0.01^2 (m/s^2)^2 per step"] > 0.8
