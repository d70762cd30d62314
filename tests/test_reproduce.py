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
    assert "## Controller payload mismatch and the gains λ1, λ2" in text and "mismatched runs stay within" in text
    assert "Which reading would give the paper's 1.37 kg?" in text and "Match: " in text
    # every figure the index names for the included case was written
    import re

    named = set(re.findall(r"`figures/case1/([a-z_0-9]+\.png)`", text))
    assert {"path.png", "flexural.png", "deviation.png", "torque_joint1.png"} <= named
    for f in named:
        assert (tmp_path / "figures" / "case1" / f).stat().st_size > 10_000, f


def test_mismatch_study_matched_model_is_exact_and_mismatch_is_not():
    """Matched controller model: θ ≡ θ_d to round-off (eq. 9 is exact). Underestimating the payload by
    10 % with the paper's gains: the joints leave θ_d by more than 1 mrad within 0.3 s (measured 8.7 mrad);
    the stiffer gains reduce that error (measured 1.2 mrad with λ = 40/400)."""
    import tomllib

    from dlcc.case import resolve_case_path
    from dlcc.mismatch import mismatch_study

    data = tomllib.loads(resolve_case_path("case1").read_text())
    data["path"]["duration_s"] = 0.3
    rows = {(r.lambda1, round(r.assumed_kg / r.carried_kg, 3)): r
            for r in mismatch_study(data, gains=((1.1, 0.1), (40.0, 400.0)), fractions=(0.9, 1.0))}
    for lam in (1.1, 40.0):
        assert rows[(lam, 1.0)].status == "completed" and rows[(lam, 1.0)].peak_joint_error_rad < 1e-9
    assert rows[(1.1, 0.9)].peak_joint_error_rad > 1e-3
    assert rows[(40.0, 0.9)].peak_joint_error_rad < rows[(1.1, 0.9)].peak_joint_error_rad
