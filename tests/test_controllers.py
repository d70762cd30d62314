"""Controllers other than the paper's: interface, robustness on a finer plant and a wrong payload, MuJoCo.

Tolerances and why:
* a finer plant (4 elements per link) under a controller designed on the 1-element problem: the
  rigid-model controllers need no flexible model, so the first arm modes (which set the deviation)
  converge to < 1 % between 1 and 4 elements (``dlcc modes``) and the peak deviation may move by
  that much plus the third mode's 17 % stiffness error at 1 element weighted by its small share:
  5 % is allowed;
* MuJoCo against the analytic closed loop under the same controller: the targets of issue 12
  (deviation NRMSE ≤ 0.10, peak within 5 %), as for the ideal closed loop in ``test_mujoco.py``.
"""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest

from dlcc.case import parse_case
from dlcc.cli import main
from dlcc.controllers import BY_NAME, describe
from dlcc.controllers.base import default_bandwidth_hz
from dlcc.errors import CaseFileError, DlccError
from dlcc.problem import build_problem
from dlcc.simulation import simulate
from tests.cases import case_dict

NEW = ("joint_pd", "fe_feedforward_pd")


def _problem(controller: str, name: str = "case1", duration_s: float = 0.5, n_elements: int | None = None,
             **control):
    data = copy.deepcopy(case_dict(name))
    data["path"]["duration_s"] = duration_s
    data["control"] = {"type": controller, **control}
    return build_problem(parse_case(data), n_elements=n_elements)


def _joint_error(problem, run, theta_index=None) -> float:
    k = len(run.t_s)
    th = problem.arm.theta_index if theta_index is None else theta_index
    return float(np.abs(run.q[:, th] - problem.joint_ref[:k, 0]).max())


def test_control_table_selects_the_controller_and_defaults_to_the_paper():
    data = case_dict("case1")
    assert parse_case(data).control.type == "feedback_linearization"
    del data["control"]
    spec = parse_case(data).control
    assert (spec.type, spec.lambda1, spec.lambda2) == ("feedback_linearization", 1.1, 0.1)
    data["control"] = {"type": "joint_pd", "bandwidth_hz": -1.0}
    with pytest.raises(CaseFileError, match=r"control\.bandwidth_hz"):
        parse_case(data)
    data["control"] = {"type": "pid"}
    with pytest.raises(CaseFileError, match=r"control.type must be one of .* \(got type = .pid.\)"):
        parse_case(data)


def test_default_gains_follow_the_arm():
    """Joint PD gains K_p = J ω², K_d = 2 ζ J ω with ω a quarter of the first locked-joint mode."""
    from dlcc.controllers.base import first_arm_mode_hz, joint_inertia_kg_m2

    p = _problem("joint_pd")
    g = BY_NAME["joint_pd"].gains(p, p.case.control)
    f1 = first_arm_mode_hz(p, p.case.dlcc.initial_payload_kg)
    assert 9.0 < f1 < 11.0  # case 1's first arm mode, 9.9 Hz (README)
    assert g["bandwidth_hz"] == pytest.approx(0.25 * f1)
    j = joint_inertia_kg_m2(p, 0.5)
    w = 2 * np.pi * g["bandwidth_hz"]
    np.testing.assert_allclose(g["stiffness_nm_rad"], j * w * w)
    np.testing.assert_allclose(g["damping_nm_s_rad"], 2 * j * w)
    # the rigid inertia about joint 2 of a 0.96 kg, 1.2 m rod with 0.5 kg at its tip
    assert j[1] == pytest.approx(0.96 * 1.2**2 / 3 + 0.5 * 1.2**2, rel=1e-12)


@pytest.mark.slow
@pytest.mark.parametrize("controller", NEW)
def test_controller_is_bounded_on_a_finer_plant(controller):
    """4-element plant, controller from the 1-element problem: bounded, joints near θ_d, deviation converged."""
    coarse = _problem(controller, n_elements=1)
    fine = build_problem(coarse.case, n_elements=4)
    ref = simulate(coarse, 0.5)
    run = simulate(coarse, 0.5, arm=fine.arm_with_payload(0.5))
    assert ref.completed and run.completed, run.message
    assert _joint_error(coarse, run, fine.arm.theta_index) < 5e-3  # rad: the joint loop holds θ_d (bandwidth 2.5 Hz)
    assert run.peak_deviation_m < coarse.case.dlcc.accuracy_bound_m
    assert run.peak_deviation_m == pytest.approx(ref.peak_deviation_m, rel=0.05)


@pytest.mark.parametrize("controller", NEW)
@pytest.mark.parametrize("factor", [0.8, 1.2])
def test_controller_is_bounded_with_a_wrong_payload(controller, factor):
    """±20 % payload error in the feed-forward, at the case's initial load: bounded, and it shows.

    The feedback is soft by design (2.5 Hz), so the feed-forward carries the motion and a wrong
    payload shows in the joint error and the tip deviation. Measured over the first 0.5 s (right → wrong):
    joint_pd 2.2 → 7.3 mrad and 7.8 → 16.9 mm at −20 %, 2.2 → 3.0 mrad and 7.8 → 9.1 mm at +20 %;
    fe_feedforward_pd 0 → 5.5 and 6.1 mrad, 12.7 → 17.2 and 20.0 mm. Bounded here means joints within 15 mrad
    (twice the largest) and the tip within the case's own accuracy bound; shows, that the wrong payload's joint
    error is at least 1.2 times the right one's (1.36 at least) and its peak deviation at least 5 % off (15 % at
    least), so a controller that ignored the payload it is told would fail.
    """
    p = _problem(controller, n_elements=1)
    right = simulate(p, 0.5)
    wrong = simulate(p, 0.5, controller_payload_kg=factor * 0.5)
    assert right.completed and wrong.completed, wrong.message
    assert _joint_error(p, wrong) < 0.015
    assert wrong.peak_deviation_m < p.case.dlcc.accuracy_bound_m
    assert _joint_error(p, wrong) > 1.2 * _joint_error(p, right)
    assert abs(wrong.peak_deviation_m / right.peak_deviation_m - 1) > 0.05


def test_the_paper_controller_is_still_exact_on_its_own_model():
    p = _problem("feedback_linearization", n_elements=1)
    run = simulate(p, 0.5)
    assert run.completed and _joint_error(p, run) < 1e-9


@pytest.mark.slow
@pytest.mark.parametrize("link_model", ["flex", "hinge_chain"])
@pytest.mark.parametrize("controller", NEW)
def test_controller_on_mujoco_agrees_with_the_analytic_closed_loop(controller, link_model):
    """The same law on MuJoCo's measured state (control every 0.5 ms, joint PD in the drive), 0.5 s of case 1."""
    from mujoco_sim import settings_for
    from mujoco_sim.simulate import simulate_mujoco
    from mujoco_sim.validate import Comparison

    p = _problem(controller, n_elements=1)
    a = simulate(p, 0.5)
    r = simulate_mujoco(p, 0.5, settings_for(p.case, link_model=link_model))
    assert r.completed, r.message
    m = Comparison("initial_load", 0.5, a, r).metrics()
    assert m["deviation_nrmse"] < 0.10
    assert abs(m["peak_deviation_rel"]) < 0.05
    assert max(m["torque_nrmse"]) < 0.10


def test_controllers_command_lists_every_controller(capsys):
    assert main(["controllers", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert [r["name"] for r in rows] == list(BY_NAME)
    assert all("parameters" in r and "gains" in r for r in rows)
    assert rows == json.loads(json.dumps(describe(_problem("joint_pd", duration_s=2.0)), default=float))


def test_the_gains_described_for_a_case_are_its_own_table_s():
    """A case that sets its joint_pd bandwidth is described with the gains it runs, not the defaults' (it was)."""
    default = {r["name"]: r["gains"] for r in describe(_problem("joint_pd"))}
    own = {r["name"]: r["gains"] for r in describe(_problem("joint_pd", bandwidth_hz=5.0))}
    ratio = np.array(own["joint_pd"]["stiffness_nm_rad"]) / np.array(default["joint_pd"]["stiffness_nm_rad"])
    default_hz = default_bandwidth_hz(_problem("joint_pd"))
    np.testing.assert_allclose(ratio, (5.0 / default_hz) ** 2, rtol=1e-12)  # K_p = J ω²
    assert own["fe_feedforward_pd"] == default["fe_feedforward_pd"]  # the others keep their defaults


@pytest.mark.slow
def test_run_with_controller_option_records_it(tmp_path, capsys):
    out = tmp_path / "pd"
    code = main(["run", "case1", "--controller", "joint_pd", "--no-exact", "--no-plots", "--out", str(out)])
    assert code == 0
    res = json.loads((out / "result.json").read_text())
    assert res["controller"]["name"] == "joint_pd"
    assert res["controller"]["gains"]["stiffness_nm_rad"][0] > 0
    assert res["dlcc_kg"] > 0
    # the log embeds the case with the replaced [control] table: resimulation reproduces every run
    from dlcc.log.reader import read_log
    from dlcc.log.replay import resimulate

    diffs = resimulate(read_log(out / "run.mcap"))
    assert diffs and all(d["theta_rad"] == 0.0 and d["torque_nm"] == 0.0 for d in diffs.values())
    with pytest.raises(SystemExit) as err:
        main(["run", "--controller", "nope"])
    assert err.value.code == 2


@pytest.mark.slow
def test_controller_study_tables():
    """The report's section on a shortened case 1: every controller, the paper's law failing on MuJoCo."""
    from dlcc.case import load_case
    from mujoco_sim.controller_study import controller_markdown, controller_study

    case, text = load_case("case1")
    short = case.model_copy(update={"path": case.path.model_copy(update={"duration_s": 0.3})})
    rows = controller_study(short, text, plant_elements=2, mujoco_dlcc=False, exact=False)
    by = {r.controller: r for r in rows}
    assert list(by) == list(BY_NAME)
    assert by["feedback_linearization"].mujoco["mujoco_status"] == "diverged"
    assert by["feedback_linearization"].finer_plant is None
    for name in NEW:
        r = by[name]
        assert r.finer_plant.status == "completed" and r.mujoco["mujoco_status"] == "completed"
        assert r.mujoco["deviation_nrmse"] < 0.10 and abs(r.mujoco["peak_deviation_rel"]) < 0.05
        assert r.analytic_dlcc.dlcc_kg > 0
    md = "\n".join(controller_markdown(rows, 2, {"case1": 1.0}))
    assert md.count("| case1 |") == 2 * len(BY_NAME)  # a robustness row and a DLCC row per controller
    assert "closed / open" in md and "| diverged: " in md


def test_controller_study_takes_a_known_study_of_the_same_case_only(monkeypatch):
    """The report hands the controller study its closed-loop study of the case's own controller: that row takes
    its analytic DLCC from it and runs no study; a known study of another case (here: another duration) is not
    taken for it."""
    import mujoco_sim.controller_study as cs
    from dlcc.case import load_case
    from dlcc.study import run_study

    case, text = load_case("case1")
    short = case.model_copy(update={"path": case.path.model_copy(update={"duration_s": 0.2})})
    shorter = case.model_copy(update={"path": case.path.model_copy(update={"duration_s": 0.15})})
    known = run_study(build_problem(short, text), exact=False)
    other = run_study(build_problem(shorter, text), exact=False)
    studied: list[str] = []
    monkeypatch.setattr(cs, "run_study", lambda problem, **kw: studied.append(problem.case.control.type)
                        or run_study(problem, **kw))
    rows = cs.controller_study(short, text, plant_elements=1, mujoco=False, exact=False, known_studies=[other, known])
    assert sorted(studied) == sorted(n for n in BY_NAME if n != short.control.type)
    own = next(r for r in rows if r.controller == short.control.type)
    assert own.analytic_dlcc == cs.DlccSummary.of(known)
    studied.clear()
    cs.controller_study(short, text, plant_elements=1, mujoco=False, exact=False, known_studies=[other])
    assert sorted(studied) == sorted(BY_NAME)


def test_fe_feedforward_pd_on_its_own_model_is_the_paper_closed_loop():
    """On the plant that is its model the PD sees no error: θ ≡ θ_d, the paper's torques and deviation.

    ``simulate`` then returns the feed-forward run itself (the paper's closed loop); integrated in
    full (the plant passed explicitly), the loop differs from it only by the feed-forward table's
    linear interpolation between its 0.5 ms rows (measured: 2e-7 rad of joint error, 0.012 N·m of
    torque on a 60 N·m peak, 1e-6 m of deviation).
    """
    paper = _problem("feedback_linearization", n_elements=1)
    fe = _problem("fe_feedforward_pd", n_elements=1)
    a, shortcut, full = simulate(paper, 0.5), simulate(fe, 0.5), simulate(fe, 0.5, arm=fe.arm_with_payload(0.5))
    assert a.completed and shortcut.completed and full.completed, full.message
    np.testing.assert_array_equal(shortcut.tip_m, a.tip_m)
    assert _joint_error(fe, full) < 1e-6
    np.testing.assert_allclose(full.torque_nm, a.torque_nm, atol=1e-3 * np.abs(a.torque_nm).max())
    assert full.peak_deviation_m == pytest.approx(a.peak_deviation_m, rel=1e-4)
    assert shortcut.n_rhs == a.n_rhs < full.n_rhs  # the shortcut integrated the model once, without the stiff PD


def test_fe_feedforward_pd_ends_where_its_model_diverges():
    """20 kg on case 1: the model under eq. 9 leaves the small-deflection range at 0.352 s. A plant as heavy leaves it
    too, within an output interval; a light plant (0.5 kg, its tips 0.07 m of the 0.12 m range) runs on to the
    table's end, and the run ends there, saying why."""
    fe = _problem("fe_feedforward_pd", n_elements=1)
    paper = simulate(_problem("feedback_linearization", n_elements=1), 20.0)
    run = simulate(fe, 20.0, arm=fe.arm_with_payload(20.0))  # integrated, not the own-model shortcut
    assert paper.status == run.status == "diverged"
    # within one output interval (0.5 ms): a divergence is seen at the end of an integrator step, and the two runs
    # take their own steps (0.3515 s against 0.352 s)
    assert run.t_s[-1] == pytest.approx(paper.t_s[-1], abs=6e-4)
    light = simulate(fe, 0.5, controller_payload_kg=20.0)
    assert light.status == "diverged" and light.t_s[-1] == pytest.approx(paper.t_s[-1], abs=1e-9)
    assert "feed-forward ends at t = 0.352 s" in light.message and "20 kg" in light.message


@pytest.mark.slow
def test_drive_laws_run_on_mujoco_as_one_rollout():
    """A feed-forward + joint PD law is a known control sequence: the batch gives each run as a single run does."""
    from mujoco_sim.simulate import simulate_mujoco, simulate_mujoco_batch

    p = _problem("fe_feedforward_pd", duration_s=0.3)
    one = simulate_mujoco(p, 0.7)
    batch = simulate_mujoco_batch(p, [0.3, 0.7], control="closed_loop")
    assert [r.payload_kg for r in batch] == [0.3, 0.7] and all(r.completed for r in batch)
    np.testing.assert_allclose(batch[1].tip_m, one.tip_m, rtol=0, atol=1e-12)
    np.testing.assert_allclose(batch[1].torque_nm, one.torque_nm, rtol=0, atol=1e-9)
    assert batch[0].peak_deviation_m != batch[1].peak_deviation_m
    with pytest.raises(DlccError, match="needs the measured state"):
        simulate_mujoco_batch(_problem("feedback_linearization", duration_s=0.3), [0.5], control="closed_loop")


def test_open_loop_sources_do_not_depend_on_the_case_controller():
    """The open loop and MuJoCo's servo never build the controller: its feed-forward cannot end them (review)."""
    from mujoco_sim.simulate import simulate_mujoco

    fe, pd = _problem("fe_feedforward_pd", n_elements=1), _problem("joint_pd", n_elements=1)
    a, b = simulate(fe, 20.0, control="rigid_feedforward"), simulate(pd, 20.0, control="rigid_feedforward")
    assert a.t_s[-1] == b.t_s[-1] == 0.5 and a.status == b.status
    np.testing.assert_array_equal(a.tip_m, b.tip_m)
    servo = simulate_mujoco(fe, 20.0, control="joint_servo", duration_s=0.45)
    # the servo's own arm leaves the small-deflection range (as the paper's loop does), not the controller's table
    assert "MuJoCo arm diverged" in servo.message and "feed-forward" not in servo.message
