"""CI runs the viewer example on its synthetic run and checks the page it writes."""

from __future__ import annotations


def test_open_viewer_example_writes_a_page(tmp_path, tools, run_example):
    page = tmp_path / "demo.html"
    done = run_example("open_viewer.py", "--html", page, cwd=tmp_path)
    assert "200 frames, 0 unreachable" in done.out and f"wrote {page}" in done.out
    state = tools.scene_state(page.read_text(encoding="utf-8"))
    assert any("animation" in node for node in state.values())
    assert state["/meshcat/hexapod/reference"]["properties"]["visible"] is True
