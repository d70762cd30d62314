"""Runs shared between designs that move alike: which designs do, and that a shared run is the run."""

from __future__ import annotations

import copy
from dataclasses import fields

import numpy as np
import pytest

import dlcc.shared_runs as shared_runs
from dlcc.case import parse_case
from dlcc.parallel import thread_map
from dlcc.problem import build_problem
from dlcc.shared_runs import SharedRuns, motion_key
from dlcc.simulation import simulate
from dlcc.sweep import design_threads, evaluate_design, motion_groups, run_sweep
from tests.cases import case_dict


def _base(duration_s: float = 0.3) -> dict:
    data = copy.deepcopy(case_dict("case1"))
    data["path"]["duration_s"] = duration_s
    return data


def _problem(data: dict, **build):
    return build_problem(parse_case(data), **build)


def test_only_motors_and_the_accuracy_bound_leave_the_motion_alike():
    base = _base()
    key = motion_key(_problem(base))
    judged = copy.deepcopy(base)
    judged["links"][1]["motor"]["stall_torque_nm"] *= 2.0
    judged["links"][0]["motor"]["speed_coefficient_nm_s_rad"] = 0.0
    judged["dlcc"]["accuracy_bound_m"] *= 3.0
    judged["dlcc"]["search_scan_points"] = 7
    judged["name"] = "another"
    assert motion_key(_problem(judged)) == key
    for section, field, value in (("dlcc", "payload_gyration_radius_m", 0.05), ("simulation", "output_step_s", 1e-3),
                                  ("simulation", "rtol", 1e-7), ("control", "lambda1", 2.0)):
        other = copy.deepcopy(base)
        other.setdefault(section, {})[field] = value
        assert motion_key(_problem(other)) != key, field
    # the initial load m_e only judges under the paper's law, and tunes the gains of the drive laws
    lighter = copy.deepcopy(base)
    lighter["dlcc"]["initial_payload_kg"] = 0.2
    assert motion_key(_problem(lighter)) == key
    for name in ("joint_pd", "fe_feedforward_pd"):
        drive, drive_lighter = copy.deepcopy(base), copy.deepcopy(lighter)
        drive["control"] = drive_lighter["control"] = {"type": name}
        assert motion_key(_problem(drive)) != motion_key(_problem(drive_lighter)), name
    stiffer = copy.deepcopy(base)
    stiffer["links"][0]["area_moment_m4"] *= 2.0
    assert motion_key(_problem(stiffer)) != key
    assert motion_key(_problem(base, n_elements=2)) != key  # the build's overrides are part of the motion


def test_a_shared_run_is_the_run_of_the_other_design_bit_for_bit(monkeypatch):
    base = _base()
    other = copy.deepcopy(base)
    other["links"][1]["motor"]["stall_torque_nm"] = 11.0
    other["links"][1]["motor"]["speed_coefficient_nm_s_rad"] = 0.7
    a, b = _problem(base), _problem(other)
    shared = SharedRuns()
    first, second = shared(a, 0.4), shared(b, 0.4)
    assert (shared.simulated, shared.shared) == (1, 1)
    fresh = simulate(b, 0.4)
    for f in fields(fresh):
        if f.name != "wall_time_s":
            got, want = getattr(second, f.name), getattr(fresh, f.name)
            assert np.array_equal(got, want) if isinstance(want, np.ndarray) else got == want, f.name
    assert not np.array_equal(second.upper_bound_nm, first.upper_bound_nm)  # judged by b's motors, not a's
    assert shared(a, 0.5) is not first and shared.simulated == 2  # another payload is another run
    # the two designs hold the same state arrays: a run is read-only, so neither can change the other's
    assert second.q is first.q
    for run in (first, second, fresh):
        for name in ("q", "torque_nm", "tip_m", "upper_bound_nm"):
            with pytest.raises(ValueError, match="read-only"):
                getattr(run, name)[0, 0] = 1.0


def test_the_kept_runs_stay_within_their_budget():
    p = _problem(_base())
    run_bytes = sum(v.nbytes for v in vars(simulate(p, 0.0)).values() if hasattr(v, "nbytes"))
    shared = SharedRuns(budget_bytes=int(2.5 * run_bytes))
    for m in (0.0, 0.1, 0.2, 0.0):  # 0 kg was let go for 0.2 kg: simulated again
        shared(p, m)
    assert (shared.simulated, shared.shared) == (4, 0)
    shared(p, 0.0)
    assert shared.shared == 1


def test_shared_runs_called_from_several_threads_keep_one_run_per_payload():
    """A design's batch calls its simulator from several threads (short sweeps, :func:`design_threads`)."""
    p = _problem(_base())
    shared = SharedRuns()
    payloads = [0.0, 0.1, 0.2, 0.0, 0.1, 0.2, 0.3, 0.3]
    runs = thread_map(lambda m: shared(p, m), payloads, 4)
    assert shared.simulated + shared.shared == len(payloads) and shared.simulated >= 4
    simulated = shared.simulated
    for m, run in zip(payloads, runs, strict=True):  # each payload kept once, the same run as any simulation of it
        assert run.payload_kg == m and np.array_equal(run.q, shared(p, m).q)
    assert shared.simulated == simulated  # every payload was kept: all handed out again


def test_a_design_without_the_exact_search_runs_only_what_its_row_reads(monkeypatch):
    """A sweep's row reads no verification run (eq. 19's check at C m_e and (1 + C) m_e). Without the exact search,
    which takes them as known payloads, a design runs only its no-load and initially loaded runs, and its row is
    the full study's."""
    from dlcc.study import RunLabel, run_study

    base = _base()
    calls = []
    real = shared_runs.simulate
    stopping = []  # the payloads simulated to stop after their first violation: the exact search's own runs
    monkeypatch.setattr(shared_runs, "simulate", lambda p, m, stop_at_violation=False: (
        calls.append(m), stop_at_violation and stopping.append(m), real(p, m, stop_at_violation=stop_at_violation))[-1])
    row = evaluate_design(base, {}, exact=False, simulator=SharedRuns())
    assert sorted(calls) == [0.0, base["dlcc"]["initial_payload_kg"]]
    full = run_study(_problem(base), exact=False)
    assert full.verification is not None and RunLabel.PAPER_DLCC in full.runs
    assert (row["status"], row["dlcc_kg"], row["dlcc_additional_kg"], row["peak_deviation_m"]) == (
        full.status, full.coefficients.dlcc_as_printed_kg, full.coefficients.dlcc_additional_kg,
        full.runs[RunLabel.INITIAL_LOAD].peak_deviation_m)
    calls.clear()
    evaluate_design(base, {}, exact=True, simulator=SharedRuns())
    c = full.coefficients  # with the exact search the verifications run too: they are the search's known payloads
    assert max(c.dlcc_as_printed_kg, 0.0) in calls and max(c.dlcc_additional_kg, 0.0) in calls
    known = {0.0, base["dlcc"]["initial_payload_kg"], max(c.dlcc_as_printed_kg, 0.0), max(c.dlcc_additional_kg, 0.0)}
    assert stopping and sorted(set(calls) - known) == sorted(stopping)  # the search's runs, and only they, stop
    calls.clear()
    strict = copy.deepcopy(base)
    strict["dlcc"]["accuracy_bound_m"] = 1e-9  # infeasible without load: the search ends at 0 kg at once
    row = evaluate_design(strict, {}, exact=True, simulator=SharedRuns())
    assert row["status"] == row["exact_status"] == "infeasible_without_load"
    assert sorted(calls) == [0.0, base["dlcc"]["initial_payload_kg"]]


def test_a_short_sweep_gives_its_designs_the_idle_cores():
    assert design_threads(groups=3, workers=2) == 2  # its last design runs alone: its batches use both cores
    assert design_threads(groups=4, workers=2) == 1  # enough tasks to keep both busy: one thread each
    assert design_threads(groups=1, workers=1) == 1


def test_designs_group_by_motion_and_keep_the_workers_busy():
    base = _base()
    pending = [{"links.1.motor.stall_torque_nm": t, "links.0.area_moment_m4": i}
               for i in (3e-8, 5.5e-8) for t in (20.0, 40.0, 60.0, 80.0)]
    assert motion_groups(base, pending, workers=1) == [[0, 1, 2, 3], [4, 5, 6, 7]]
    assert motion_groups(base, pending, workers=2) == [[0], [1], [2], [3], [4], [5], [6], [7]]
    assert motion_groups(base, pending[:4] * 4, workers=2) == [[0, 1], [2, 3], [4, 5], [6, 7], [8, 9], [10, 11],
                                                              [12, 13], [14, 15]]
    broken = [{"links.0.length_m": -1.0}, {"links.0.length_m": -1.0}]
    assert motion_groups(base, broken, workers=1) == [[0], [1]]  # unparsed: each alone


@pytest.mark.slow
def test_a_motor_sweep_simulates_each_motion_once_with_the_rows_of_separate_studies(monkeypatch, tmp_path):
    """A motor sizing sweep in one process: the rows are those of studies run one by one, and the no-load and
    initially loaded runs (and the exact search's scan, where accuracy binds) are simulated once."""
    base = _base(0.6)
    fields_ = [("links.1.motor.stall_torque_nm", [30.0, 60.0, 160.0])]
    calls = []
    real = shared_runs.simulate
    stopping = []  # the payloads simulated to stop after their first violation: the exact search's own runs
    monkeypatch.setattr(shared_runs, "simulate", lambda p, m, stop_at_violation=False: (
        calls.append(m), stop_at_violation and stopping.append(m), real(p, m, stop_at_violation=stop_at_violation))[-1])
    res = run_sweep(base, fields_, tmp_path / "motors.csv", workers=1)
    alone = [evaluate_design(base, {"links.1.motor.stall_torque_nm": t}) for t in (30.0, 60.0, 160.0)]
    for row, ref in zip(sorted(res.rows, key=lambda r: r["links.1.motor.stall_torque_nm"]), alone, strict=True):
        assert {k: v for k, v in row.items() if k != "wall_time_s"} == {k: v for k, v in ref.items()
                                                                         if k != "wall_time_s"}
    assert calls.count(0.0) == 1 and calls.count(base["dlcc"]["initial_payload_kg"]) == 1
    assert len(calls) == len(set(calls))


def test_a_run_stopped_after_its_first_violation_serves_only_designs_it_has_judged():
    """An exact search's run ends after its first violation under its design's bounds. Another design that moves
    alike gets from it only what its own stopped run would be: cut at the end of its own first violation if the
    kept run holds it, else a fresh simulation; a whole run is never served from a stopped one. (A stricter
    accuracy bound is violated earlier and longer: its first violation ends later.)"""
    from dlcc.simulation import SAMPLED_FIELDS, RunStatus

    base = _base()
    m = 0.5
    peak = simulate(_problem(base), m).peak_deviation_m
    bounds = {"strict": 0.4 * peak, "middle": 0.8 * peak, "lax": 2.0 * peak}
    problems = {}
    for name, bound in bounds.items():
        data = copy.deepcopy(base)
        data["dlcc"]["accuracy_bound_m"] = bound
        problems[name] = _problem(data)
    fresh = {name: simulate(p, m, stop_at_violation=True) for name, p in problems.items()}
    assert [fresh[n].status for n in bounds] == [RunStatus.STOPPED_INFEASIBLE] * 2 + [RunStatus.COMPLETED]
    assert len(fresh["middle"].t_s) < len(fresh["strict"].t_s)

    def same(a, b):
        return a.status == b.status and all(np.array_equal(getattr(a, f), getattr(b, f)) for f in SAMPLED_FIELDS)

    shared = SharedRuns()
    assert same(shared.stopping(problems["middle"], m), fresh["middle"]) and shared.simulated == 1
    assert same(shared.stopping(problems["strict"], m), fresh["strict"]) and shared.simulated == 2  # not held
    assert same(shared.stopping(problems["middle"], m), fresh["middle"]) and shared.simulated == 2  # cut from it
    assert same(shared(problems["strict"], m), simulate(problems["strict"], m)) and shared.simulated == 3  # whole
    assert same(shared.stopping(problems["lax"], m), fresh["lax"]) and shared.simulated == 3  # from the whole run
    assert same(shared.stopping(problems["strict"], m), fresh["strict"]) and shared.simulated == 3
