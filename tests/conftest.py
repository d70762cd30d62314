"""Shared fixtures (helpers that are plain functions live in :mod:`tests.cases`)."""

from __future__ import annotations

import pytest

from dlcc.case import load_case
from dlcc.problem import build_problem


@pytest.fixture(scope="session")
def case1_problem():
    case, text = load_case("case1")
    return build_problem(case, text)
