"""CI runs the accuracy-budget example and checks its report."""

from __future__ import annotations


def test_budget_study_example_writes_its_report(tmp_path, run_example) -> None:
    done = run_example("budget_study.py", "--out", tmp_path / "report")
    report = (tmp_path / "report" / "report.md").read_text()
    assert "## Contributions at home" in report
    assert "dominant" in done.out
    assert list((tmp_path / "report").glob("*.png")), "the report has no figures"
