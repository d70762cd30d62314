"""Closed loop vs open loop: the compare command on a reduced case."""

from __future__ import annotations

import json

import pytest

from dlcc.comparison import compare, compare_table, write_compare
from tests.cases import reduced_problem


@pytest.mark.slow
def test_compare_writes_both_studies_and_their_ratio(tmp_path):
    p = reduced_problem("case2", duration_s=3.25)
    comparison = compare(p, exact=True)
    files = write_compare(comparison, tmp_path)
    saved = json.loads((tmp_path / "compare.json").read_text())
    assert saved == comparison.to_dict() and saved["case"] == "case2"
    assert saved["closed_loop"]["control"] == "closed_loop"
    assert saved["open_loop_result"]["control"] == "rigid_feedforward"
    c, o = saved["closed_loop"], saved["open_loop_result"]
    assert c["initial_load_peak_joint_error_rad"] < 1e-8 < o["initial_load_peak_joint_error_rad"]
    assert saved["closed_over_open"]["exact_dlcc_kg"] == c["exact_dlcc_kg"] / o["exact_dlcc_kg"]
    assert {f.name for f in files} >= {"compare.json", "compare_path.png", "compare_deviation.png",
                                        "compare_torque_joint1.png"}
    assert comparison.closed_loop.exact_dlcc_kg == c["exact_dlcc_kg"] and comparison.opened.problem is p
    assert "exact DLCC" in compare_table(comparison)


def test_a_comparison_of_searches_stopped_at_their_limit_shows_lower_bounds_and_no_ratio():
    """Both loops feasible up to [dlcc] search_max_kg: each capacity is "≥", none binds, and no ratio of two lower
    bounds is given. (The closest constraints were shown as binding, and the open loop's search bracketed its
    capacity with a known infeasible run above the limit: 1.641 kg, beyond the limit it was given.)"""
    comparison = compare(reduced_problem("case1", duration_s=0.3, dlcc={"search_max_kg": 0.01}))
    assert comparison.closed_loop.exact_status == comparison.open_loop.exact_status == "not_bracketed"
    assert comparison.closed_over_open("exact_dlcc_kg") is None
    exact_row, *_ = (line for line in compare_table(comparison).splitlines() if line.startswith("exact DLCC"))
    assert exact_row.split()[3:7] == ["≥", "0.01", "≥", "0.01"]
    assert compare_table(comparison).count("none below the search limit (closest there: torque") == 2
