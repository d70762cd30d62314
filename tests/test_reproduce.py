"""The reproduction report runs end to end on a reduced case."""

from __future__ import annotations

from dlcc.reproduce import build_report


def test_report_on_a_reduced_case(tmp_path):
    path = build_report(tmp_path, ("case1",), workers=1, duration_override_s=0.3)
    text = path.read_text()
    assert "| exact DLCC (simulation, ±1e-3 kg) |" in text and "modal damping ratio" in text
    assert "- case1: torque binds" in text or "- case1: accuracy binds" in text or "not testable" in text
    assert "`elbow`: ASSUMPTION" in text or "ASSUMPTION" in text
    assert (tmp_path / "figures" / "case1" / "compare_deviation.png").is_file()
