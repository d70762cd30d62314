"""Shipped cases as data, and reduced copies of them that simulate quickly (helpers for the tests)."""

from __future__ import annotations

import copy
import tomllib

from dlcc.case import parse_case, resolve_case_path
from dlcc.problem import Problem, build_problem


def case_dict(name: str) -> dict:
    """A shipped case file as the TOML dict (a fresh copy each call)."""
    return tomllib.loads(resolve_case_path(name).read_text())


def reduced_problem(name: str = "case1", duration_s: float = 0.5, **changes) -> Problem:
    """A shipped case with a shorter duration (and optional top-level section changes)."""
    data = copy.deepcopy(case_dict(name))
    data["path"]["duration_s"] = duration_s
    for section, values in changes.items():
        data.setdefault(section, {}).update(values)
    return build_problem(parse_case(data))
