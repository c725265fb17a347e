"""The budget runs on what the model file's encoder compensation leaves of the screw's errors."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import tomli_w

from estimation.compensation import EncoderCompensation
from hexapod.budget.sources import Backlash, LeadError, PeriodicLeadError
from hexapod.budget.spec import BudgetSpec
from hexapod.budget.static import static_budget
from hexapod.config import load_config
from hexapod.geometry import HexapodGeometry


def _screw_rows(spec: BudgetSpec) -> dict[str, object]:
    return {type(s).__name__: s for s in spec.sources
            if isinstance(s, (LeadError, PeriodicLeadError, Backlash))}


def test_compensation_shrinks_the_screws_rows_to_its_residuals(tmp_path: Path) -> None:
    comp = EncoderCompensation(backlash_m=8e-6, backlash_std_m=0.15e-6, backlash_identified=True,
                               residual_rms_m=0.6e-6, method="reference", source="run.csv")
    path = tmp_path / "machine.toml"
    path.write_text(tomli_w.dumps({"compensation": {f"strut{i}": comp.to_dict()
                                                    for i in range(1, 7)}}))
    plain = BudgetSpec.from_dict({})
    compensated = BudgetSpec.from_dict({}, config=load_config(path))
    rows = _screw_rows(compensated)
    assert rows["LeadError"].std_m_per_m == 0.0
    np.testing.assert_allclose(rows["PeriodicLeadError"].amplitude_m / np.sqrt(2), 0.6e-6)
    assert rows["Backlash"].width_m == 0.15e-6
    geometry = HexapodGeometry.default()
    poses = geometry.home_pose + np.array([0.05, 0.0, 0.05, 0.0, 0.0, 0.0, 0.0])
    before = static_budget(geometry, plain.sources, poses).combined_std
    after = static_budget(geometry, compensated.sources, poses).combined_std
    assert np.all(after[:3] < before[:3])  # every position axis gains
