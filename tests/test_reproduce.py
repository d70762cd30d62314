"""The reproduction report runs end to end on a reduced case."""

from __future__ import annotations

import pytest

from dlcc.reproduce import build_report, report_stages


@pytest.mark.slow
def test_report_on_a_reduced_case(tmp_path):
    import re

    stages: list[str] = []
    path = build_report(tmp_path, ("case1",), workers=1, duration_override_s=0.3, controllers=False,
                        on_stage=stages.append)
    text = path.read_text()
    # the progress bar's N is the stages announced; the closed- and open-loop study of the reading nearest the
    # paper is one (it ran unannounced under the mismatch study's name: 1 s of that stage's 10-16 s in the report)
    assert len(stages) == len(set(stages)) == report_stages(("case1",), controllers=False)
    assert stages[-2:] == ["controller payload mismatch", "the paper's claim under the readings nearest it"]
    assert "| exact DLCC (simulation, ±1e-3 kg) |" in text and "modal damping ratio" in text
    # the claim's line is there, whichever verdict 0.3 s of path gives (the verdicts: test_claim_verdict_thresholds)
    assert re.search(r"^- case1: (torque binds|accuracy binds|not testable)", text, re.MULTILINE)
    assert "- ASSUMPTION: the paper does not say which elbow branch" in text  # the case file's comments, quoted
    assert (tmp_path / "figures" / "case1" / "compare_deviation.png").is_file()
    assert "## Controller payload mismatch and the gains λ1, λ2" in text and "mismatched runs stay within" in text
    assert "Can any reading reproduce the paper's 1.37 kg (torque joint 1; the paper: " in text
    assert "Closest designs:" in text
    assert "Motor speeds (case file's readings, no load): joint 1:" in text
    assert "## Can any reading give the published numbers?" in text and "- case1: " in text
    assert "The same test under the reading nearest the paper" in text
    assert re.search(r"- case1 \(elbow branch: .*closed/open = [0-9.]+: the claim (holds|does not hold)", text)
    # every figure the index names for the included case was written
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
    # case 2 under the critically damped gains, whose double joint eigenvalue LAPACK may split into a "pair": halved
    # from a complex decomposition (conjugate only to rounding) it gave 5e-9 rad over the whole path, 6e-11 with the
    # full basis, 9e-11 in the real decomposition's half basis (dlcc.exponential.half_basis)
    (matched,) = mismatch_study(tomllib.loads(resolve_case_path("case2").read_text()), gains=((40.0, 400.0),),
                                fractions=(1.0,))
    assert matched.status == "completed" and matched.peak_joint_error_rad < 1e-9


@pytest.mark.slow
def test_reading_search_reproduces_the_case_and_judges_matches():
    """Every design of the search is the study of its own case (run in parallel and mapped back); the
    initial load, a paper-method-only reading, changes C m_e but keeps the exact figure; the match rule
    takes the value within 10 % and the binding constraint and joint."""
    import tomllib

    from dlcc.case import parse_case, resolve_case_path
    from dlcc.paper import PaperTarget
    from dlcc.problem import build_problem
    from dlcc.readings import READINGS, search_readings
    from dlcc.study import run_study

    data = tomllib.loads(resolve_case_path("case1").read_text())
    data["path"]["duration_s"] = 0.3
    elbow = READINGS["case1"][0]
    load = next(r for r in READINGS["case2"] if r.paper_method_only)
    load = type(load)(load.what, load.options[:2], paper_method_only=True)  # 0.5 kg (the case's), 0.25 kg
    own = run_study(build_problem(parse_case(data)), exact=True)
    b = own.exact.binding
    assert own.status == "ok" and b.constraint == "torque"
    target = PaperTarget(own.exact.payload_kg, b.constraint, b.joint, None, "")
    hit = search_readings("case1", data, readings=(elbow, load), target=target, workers=2)
    assert hit.first_is_case_file
    assert [d.labels for d in hit.designs] == [("up", "0.5 kg"), ("up", "0.25 kg"), ("down", "0.5 kg"),
                                               ("down", "0.25 kg")]
    for d in hit.designs:
        case = hit.case_data(d, data)
        assert case["path"]["elbow"] == d.labels[0]
        assert case["dlcc"]["initial_payload_kg"] == float(d.labels[1].split()[0])
        study = run_study(build_problem(parse_case(case)), exact=d.labels[1] == "0.5 kg")
        assert abs(d.figures_kg["dlcc_kg"] - study.coefficients.dlcc_as_printed_kg) < 1e-12, d.labels
        if study.exact is not None:
            assert abs(d.figures_kg["exact_dlcc_kg"] - study.exact.payload_kg) < 1e-12, d.labels
    up, up_light, down, down_light = hit.designs
    assert [d.run for d in hit.designs] == ["exact", "paper method", "exact", "paper method"]
    assert up_light.figures_kg["exact_dlcc_kg"] == up.figures_kg["exact_dlcc_kg"]
    assert down_light.figures_kg["exact_dlcc_kg"] == down.figures_kg["exact_dlcc_kg"]
    assert down.figures_kg["exact_dlcc_kg"] != up.figures_kg["exact_dlcc_kg"]
    assert up_light.figures_kg["dlcc_kg"] != up.figures_kg["dlcc_kg"]
    assert "exact_dlcc_kg" in up.matches and hit.status == "matched"
    assert "exact_dlcc_kg" not in up_light.matches  # the same arm's exact figure is counted once
    # the binding instant against a window of the duration around it, and away from it
    t = up.binding_times_s["exact_dlcc_kg"] / up.duration_s
    assert up.instant_agrees("exact_dlcc_kg", PaperTarget(m_kg := own.exact.payload_kg, "torque", None,
                                                         (t - 0.01, t + 0.01), ""))
    assert not up.instant_agrees("exact_dlcc_kg", PaperTarget(m_kg, "torque", None, (t + 0.02, t + 0.05), ""))

    def matches(kg: float, joint: int | None, constraint: str = b.constraint) -> bool:
        t = PaperTarget(kg, constraint, joint, None, "")
        return "exact_dlcc_kg" in search_readings("case1", data, readings=(elbow,), target=t, workers=1
                                                  ).designs[0].matches

    m = own.exact.payload_kg
    assert matches(m / 1.09, b.joint) and not matches(m / 1.11, b.joint)
    assert matches(m, None) and not matches(m, 3 - b.joint)
    assert not matches(m, None, "accuracy")


def test_readings_of_tables_2_and_3():
    """Table 2's motor rows by unit, its masses per metre, and case 3's circle carried by the base."""
    import tomllib

    import numpy as np

    from dlcc.case import parse_case, resolve_case_path
    from dlcc.problem import build_problem
    from dlcc.readings import READINGS

    table2 = tomllib.loads(resolve_case_path("case2").read_text())
    rows, masses = READINGS["case2"][0], READINGS["case2"][1]
    by_unit = rows.options[1].resolve(table2)
    assert (by_unit["links.0.motor.stall_torque_nm"], by_unit["links.0.motor.speed_coefficient_nm_s_rad"]) == (15, 18)
    assert (by_unit["links.1.motor.stall_torque_nm"], by_unit["links.1.motor.speed_coefficient_nm_s_rad"]) == (10, 25)
    per_metre = masses.options[1].resolve(table2)
    assert per_metre == {"links.0.mass_per_length_kg_m": 0.7, "links.1.mass_per_length_kg_m": 0.5}

    table3 = tomllib.loads(resolve_case_path("case3").read_text())
    motions = {o.label: o for o in READINGS["case3"][3].options}
    fixed = build_problem(parse_case(_applied(table3, motions["x_b = 0.25 t², circle fixed, T = 2 s"])))
    carried = build_problem(parse_case(_applied(table3, motions["x_b = 0.25 t², circle on the base, T = 2 s"])))
    base_x = 0.25 * fixed.t_s ** 2
    assert np.allclose(carried.desired_tip_m[:, 0], fixed.desired_tip_m[:, 0] + base_x, atol=1e-12)
    assert np.allclose(carried.desired_tip_m[:, 1], fixed.desired_tip_m[:, 1], atol=1e-12)


def _applied(data: dict, option) -> dict:
    import copy

    from dlcc.sweep import set_field

    out = copy.deepcopy(data)
    for path, value in option.resolve(data).items():
        set_field(out, path, value)
    return out


def test_reading_search_edge_cases():
    """Overlapping readings are refused; a first option that is not the case file is said; an arm infeasible
    without load is not re-run at other initial loads; an unbracketed exact search is no capacity."""
    import tomllib

    import pytest

    from dlcc.case import resolve_case_path
    from dlcc.readings import Option, Reading, readings_markdown, search_readings

    data = tomllib.loads(resolve_case_path("case1").read_text())
    data["path"]["duration_s"] = 0.3
    same = Reading("elbow", (Option("up", {"path.elbow": "up"}), Option("also up", {})))
    with pytest.raises(ValueError, match="give the same case"):
        search_readings("case1", data, readings=(same,), workers=1)
    reversed_elbow = Reading("elbow", (Option("down", {"path.elbow": "down"}), Option("up", {"path.elbow": "up"})))
    assert not search_readings("case1", data, readings=(reversed_elbow,), workers=1).first_is_case_file

    load = Reading("initial load", (Option("0.5 kg", {"dlcc.initial_payload_kg": 0.5}),
                                    Option("0.1 kg", {"dlcc.initial_payload_kg": 0.1})), paper_method_only=True)
    weak = tomllib.loads(resolve_case_path("case1").read_text())
    weak["path"]["duration_s"] = 0.3
    for link in weak["links"]:
        link["motor"]["stall_torque_nm"] = 1.0  # far below the torque the motion needs without load
    out = search_readings("case1", weak, readings=(load,), workers=1)
    assert [d.status for d in out.designs] == ["infeasible_without_load"] * 2
    assert [d.run for d in out.designs] == ["exact", "not run"]
    assert out.designs[1].figures_kg["dlcc_kg"] is None and out.designs[1].figures_kg["exact_dlcc_kg"] == 0.0
    assert out.designs[0].figures_kg["dlcc_kg"] < 0.0  # eq. 19's value there: not a capacity, so not shown
    rows = [line for line in readings_markdown(out) if "| infeasible_without_load |" in line]
    assert len(rows) == 4 and all("| infeasible_without_load | – | – | 0 |" in line for line in rows), rows

    capped = dict(data, dlcc=dict(data["dlcc"], search_max_kg=0.05))  # the search stops below the capacity
    one = search_readings("case1", capped, readings=(load,), workers=1).designs[0]
    assert one.status == "ok" and one.figures_kg["exact_dlcc_kg"] is None


def test_a_study_infeasible_without_load_shows_no_paper_method_capacity():
    """Eq. 19 gives a negative figure there (case 3: C m_e = −4284 kg); the compare table, the closed/open ratio and
    the claim's verdict say none, as the run summary does."""
    import re
    from dataclasses import replace

    from dlcc.coefficients import Binding
    from dlcc.comparison import Comparison, LoopSummary, compare_table
    from dlcc.reproduce import claim_verdict
    from dlcc.simulation import TorqueSource
    from dlcc.study import StudyStatus, has_paper_method_capacity

    binding = Binding("torque", 1, 1.772)
    ok = LoopSummary(TorqueSource.CLOSED_LOOP, StudyStatus.OK, 0.5493, 0.2747, 0.7747, binding, 1.031, binding,
                     None, 0.013, (0.9, 0.4), 1e-11)
    infeasible = replace(ok, status=StudyStatus.INFEASIBLE_WITHOUT_LOAD, load_coefficient=-8569.0, dlcc_kg=-4284.0,
                         dlcc_additional_kg=-4283.5, exact_dlcc_kg=0.0)
    assert not infeasible.has_paper_method and ok.has_paper_method
    assert not has_paper_method_capacity("infeasible_without_load") and has_paper_method_capacity("ok")
    both = Comparison("case3", None, None, infeasible, replace(infeasible, dlcc_kg=-4906.0))
    table = compare_table(both)
    assert "-4284" not in table and "-4906" not in table
    assert re.search(r"DLCC C m_e \[kg\] +none +none +- *\n", table), table
    assert both.closed_over_open("dlcc_kg") is None and both.to_dict()["closed_over_open"]["dlcc_kg"] is None
    one = Comparison("case3", None, None, ok, infeasible)
    assert one.closed_over_open("dlcc_additional_kg") is None and one.closed_over_open("exact_dlcc_kg") is None
    verdict = claim_verdict("case3", ok, infeasible, "dlcc_kg")
    assert "the open loop has no capacity (C m_e (eq. 19 as printed) none (infeasible without load))" in verdict
    assert "not testable: the closed-loop" in claim_verdict("case3", infeasible, ok, "dlcc_additional_kg")


def test_claim_verdict_thresholds():
    from dlcc.capacity import SearchStatus
    from dlcc.coefficients import Binding
    from dlcc.comparison import LoopSummary
    from dlcc.reproduce import claim_verdict
    from dlcc.simulation import TorqueSource
    from dlcc.study import StudyStatus

    def study(kg, constraint="torque", status=SearchStatus.FOUND):
        binding = Binding(constraint, 1 if constraint == "torque" else None, 0.1)
        return LoopSummary(TorqueSource.CLOSED_LOOP, StudyStatus.OK, 1.0, 0.5, 1.0, binding, kg, binding,
                           SearchStatus(status), 0.01, (0.5, 0.5), 1e-9)

    assert claim_verdict("c", study(1.03), study(1.0)).endswith("closed/open = 1.030: the claim holds.")
    assert claim_verdict("c", study(1.2), study(1.0)).endswith("the claim does not hold.")
    assert claim_verdict("c", study(1.2, "accuracy"), study(1.0, "accuracy")).endswith("the claim holds.")
    assert claim_verdict("c", study(1.04, "accuracy"), study(1.0, "accuracy")).endswith("the claim does not hold.")
    assert "holds only qualitatively" in claim_verdict("c", study(1.2, "accuracy"), study(0.0))
    assert "not testable" in claim_verdict("c", study(0.0), study(1.0))
    assert "not testable" in claim_verdict("c", study(2.0, status="not_bracketed"), study(1.0))


@pytest.mark.slow
def test_report_without_the_reading_search(tmp_path):
    stages: list[str] = []
    text = build_report(tmp_path, ("case1",), workers=1, duration_override_s=0.3, reading_search=False,
                        controllers=False, on_stage=stages.append).read_text()
    # the progress bar's N is the number of stages announced, each named once
    assert len(stages) == len(set(stages)) == report_stages(("case1",), reading_search=False, controllers=False)
    assert stages[0] == "case1: closed and open loop" and stages[-1] == "controller payload mismatch"
    assert "Can any reading" not in text and "## Does the paper's conclusion hold here?" in text


def test_the_mujoco_conclusion_is_computed_from_the_report_runs():
    """No measured number in the prose: what the paper's controller did on MuJoCo comes from the runs."""
    from types import SimpleNamespace

    from dlcc.reproduce import mujoco_section

    def row(case, controller, status, message=""):
        return SimpleNamespace(case=case, controller=controller,
                               mujoco={"mujoco_status": status, "mujoco_message": message})

    rows = [row("case1", "feedback_linearization", "diverged", "the MuJoCo arm diverged at t = 0.1 s"),
            row("case2", "feedback_linearization", "completed"), row("case1", "joint_pd", "completed")]
    text = "\n".join(mujoco_section(rows))
    assert ("did not complete on 1 of 2 cases in this report's runs (case1: the MuJoCo arm diverged at t = 0.1 s)"
            in text)
    alone = "\n".join(mujoco_section([]))  # without the controller runs: no claim about them, no measured figure
    assert "did not complete" not in alone and "%" not in alone
