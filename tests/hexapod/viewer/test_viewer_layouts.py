"""A 3-3 machine in the viewer: a headless Chromium screenshot shows platform and struts."""

from __future__ import annotations

import numpy as np
import pytest

from hexapod import Hexapod, HexapodGeometry
from hexapod.geometry import DEFAULT_SYMMETRIC
from hexapod.viewer import Viewer
from hexapod.viewer.browser import PLATFORM, STRUTS, colour_fractions, find_chromium, screenshot
from kinematics.euler import from_euler

pytestmark = [
    pytest.mark.browser,
    pytest.mark.skipif(find_chromium() is None,
                       reason="headless Chromium not installed (apt-get install chromium)"),
]


def test_static_page_of_a_3_3_machine(tmp_path):
    g = HexapodGeometry.symmetric(**{**DEFAULT_SYMMETRIC, "platform_pair_angle": 0.0,
                                     "base_pair_angle": 0.0}, degrees=True)
    pose = from_euler("xyz", [4.0, -3.0, 8.0], g.home_pose[:3] + np.array([0.04, -0.03, 0.05]), degrees=True)
    with Viewer(Hexapod.from_geometry(g), port=0) as viewer:
        viewer.show(pose, of="platform")
        assert viewer.status == ""
        page = viewer.save_html(tmp_path / "page.html")
    for budget_ms in (2500, 6000):  # a loaded machine gets a second, longer chance
        png = screenshot(str(page), tmp_path / f"shot{budget_ms}.png", size=(640, 480),
                         budget_ms=budget_ms, profile_dir=tmp_path / f"profile{budget_ms}")
        fractions = colour_fractions(png, {"platform": PLATFORM, "struts": STRUTS})
        # the same pixel-share floors as test_viewer_browser.py (measured there: ~2 % and ~2.6 %)
        if fractions["platform"] >= 0.005 and fractions["struts"] >= 0.006:
            break
    assert fractions["platform"] >= 0.005 and fractions["struts"] >= 0.006, fractions
