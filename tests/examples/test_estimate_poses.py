"""CI runs the pose-estimation example on a small simulated circle."""

from __future__ import annotations


def test_estimate_poses_example_runs(run_example) -> None:
    out = run_example("estimate_poses.py", "--radius-mm", "3", "--dwell-s", "0.1").out
    assert "last TCP position" in out
    for row in ("encoder only (FK)", "fused, causal (streamed)", "fused, smoothed"):
        assert row in out
