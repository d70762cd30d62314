"""A run the integrator stops early says why, naming the case fields behind it (dlcc.run_failure)."""

from __future__ import annotations

import math

from cases import case_dict

import dlcc.simulation as simulation
from dlcc.case import parse_case
from dlcc.problem import build_problem
from dlcc.run_failure import LINK_STEP_FRACTION


def _problem(data: dict, duration_s: float = 0.5):
    data["path"]["duration_s"] = duration_s
    return build_problem(parse_case(data))


def test_a_vanished_step_on_absurdly_stiff_links_names_the_link_fields():
    """A case file refuses such a link (dlcc.case.MAX_LINK_FREQUENCY_HZ); a case changed in Python without
    validation (``model_copy``) reaches the integrator, whose message names the fields."""
    import pytest

    from dlcc.errors import CaseFileError

    data = case_dict("case1")
    data["path"]["duration_s"] = 0.5
    data["links"][0]["youngs_modulus_pa"] = 1e300  # a first clamped–free mode of 1.02e146 Hz
    with pytest.raises(CaseFileError, match=r"links\[0\]: .*first clamped-free mode of 1.02e\+146 Hz, above 1e\+08 Hz"):
        parse_case(data)
    case = parse_case(case_dict("case1"))
    stiff = case.links[0].model_copy(update={"youngs_modulus_pa": 1e300})
    case = case.model_copy(update={"links": [stiff, case.links[1]],
                                   "path": case.path.model_copy(update={"duration_s": 0.5})})
    run = simulation.simulate(build_problem(case), 0.0)
    assert run.status == "diverged"
    assert "step size vanished" in run.message and "t = 0 s" in run.message
    assert "link 1: youngs_modulus_pa = 1e+300" in run.message and "those link fields are the cause" in run.message


def test_a_step_cap_hit_by_the_links_says_so_and_what_to_change(monkeypatch):
    """Under DOP853 at one element per link the paper's law steps about 0.5 ms (hω about 1.4 for the arm's 490 Hz
    top mode; the links alone: 451 Hz): the links set the steps, and the method is the case's to change."""
    monkeypatch.setattr(simulation, "MAX_STEPS", 200)
    data = case_dict("case1")
    data["simulation"] = {"method": "dop853"}
    run = simulation.simulate(_problem(data), 0.5)
    assert run.status == "step_limit"
    assert "more than 200 steps under method 'dop853'" in run.message
    assert "The steps follow the links: the links' fastest clamped–free mode is 451 Hz" in run.message
    assert "youngs_modulus_pa = 2e+11" in run.message and "[control]" not in run.message
    assert run.message.endswith('; use [simulation] method = "exprb43", which integrates the link modes exactly')


def test_a_step_cap_under_the_exponential_method_blames_neither_links_nor_controller(monkeypatch):
    monkeypatch.setattr(simulation, "MAX_STEPS", 200)
    run = simulation.simulate(_problem(case_dict("case1")), 0.5)
    assert run.status == "step_limit" and "under method 'exprb43'" in run.message
    assert "exprb43 integrates the linear part of the loop exactly" in run.message
    assert "follow" not in run.message and "the controller: [control] type = 'feedback_linearization'" in run.message


def test_an_open_loop_at_the_step_cap_names_no_controller_and_no_method_it_cannot_use(monkeypatch):
    """The rigid feed-forward runs no [control] gain and always runs DOP853, whatever [simulation] method says."""
    monkeypatch.setattr(simulation, "MAX_STEPS", 200)
    run = simulation.simulate(_problem(case_dict("case1")), 0.5, control="rigid_feedforward")
    assert run.status == "step_limit" and "under method 'dop853'" in run.message
    assert "[control]" not in run.message and "exprb43" not in run.message
    assert "path.duration_s = 0.5 s needs more steps of that size than the cap allows" in run.message


def test_a_step_cap_hit_by_a_stiff_joint_loop_names_the_controller_fields(monkeypatch):
    """A 100 kHz joint PD: its derivative gain on the hub-less link root sets steps of nanoseconds, far below the
    0.35 ms the links' fastest mode (451 Hz) needs; the message points at [control], not at the links."""
    monkeypatch.setattr(simulation, "MAX_STEPS", 5000)
    data = case_dict("case1")
    data["control"] = {"type": "joint_pd", "bandwidth_hz": 1e5}
    run = simulation.simulate(_problem(data, 0.1), 0.5)
    assert run.status == "step_limit"
    assert "follow the controller's loop: [control] type = 'joint_pd', bandwidth_hz = 100000" in run.message
    step_s = float(run.message.split(" s on average")[0].rsplit(", ", 1)[1])
    assert step_s < LINK_STEP_FRACTION / (2 * math.pi * 451.0)
