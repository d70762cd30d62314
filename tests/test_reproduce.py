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
    assert "Can any reading reproduce the paper's 1.37 kg (torque joint 1)?" in text and "Closest designs:" in text
    assert "Motor speeds (case file's readings, no load): joint 1:" in text
    assert "## Can any reading give the published numbers?" in text and "- case1: " in text
    assert "The same test under the reading nearest the paper" in text and "- case1 (elbow branch: " in text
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


def test_reading_search_reproduces_the_case_and_judges_matches():
    """The combination of first options is the case file itself, so its exact DLCC equals the study's;
    a target equal to that value (same binding) is a match, one 20 % away or with another binding is not;
    readings derived from the case (Table 2's motor rows swapped) give the table's other row."""
    import tomllib

    from dlcc.case import parse_case, resolve_case_path
    from dlcc.problem import build_problem
    from dlcc.readings import READINGS, search_readings
    from dlcc.study import run_study

    table2 = tomllib.loads(resolve_case_path("case2").read_text())
    swapped = READINGS["case2"][0].options[1].resolve(table2)
    assert swapped["links.1.motor.stall_torque_nm"] == 10.0
    assert swapped["links.1.motor.speed_coefficient_nm_s_rad"] == 25.0

    data = tomllib.loads(resolve_case_path("case1").read_text())
    data["path"]["duration_s"] = 0.3
    own = run_study(build_problem(parse_case(data)), exact=True)
    assert own.status == "ok"
    elbow = READINGS["case1"][0]
    binding = own.exact.binding
    target = (own.exact.payload_kg, binding.constraint, binding.joint)
    hit = search_readings("case1", data, readings=(elbow,), target=target, workers=1)
    assert [d.labels for d in hit.designs] == [("up",), ("down",)]
    base = hit.designs[0]
    assert abs(base.figures_kg["exact_dlcc_kg"] - own.exact.payload_kg) < 1e-12
    assert "exact_dlcc_kg" in base.matches and hit.status == "matched"
    assert hit.designs[1].figures_kg["exact_dlcc_kg"] != base.figures_kg["exact_dlcc_kg"]
    assert hit.case_data(hit.designs[1], data)["path"]["elbow"] == "down" and data["path"]["elbow"] == "up"
    far = search_readings("case1", data, readings=(elbow,), workers=1,
                          target=(1.2 * own.exact.payload_kg, binding.constraint, binding.joint))
    assert "exact_dlcc_kg" not in far.designs[0].matches
    other = "accuracy" if binding.constraint == "torque" else "torque"
    wrong = search_readings("case1", data, readings=(elbow,), workers=1,
                            target=(own.exact.payload_kg, other, None))
    assert "exact_dlcc_kg" not in wrong.designs[0].matches
