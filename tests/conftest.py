"""Shared fixtures: shipped cases, and reduced copies of them that simulate quickly."""

from __future__ import annotations

import copy
import tomllib

import pytest

from dlcc.case import load_case, parse_case, resolve_case_path
from dlcc.problem import build_problem


def case_dict(name: str) -> dict:
    return tomllib.loads(resolve_case_path(name).read_text())


def reduced_problem(name: str = "case1", duration_s: float = 0.5, **changes):
    """A shipped case with a shorter duration (and optional top-level section changes)."""
    data = copy.deepcopy(case_dict(name))
    data["path"]["duration_s"] = duration_s
    for section, values in changes.items():
        data.setdefault(section, {}).update(values)
    return build_problem(parse_case(data))


@pytest.fixture(scope="session")
def case1_problem():
    case, text = load_case("case1")
    return build_problem(case, text)
