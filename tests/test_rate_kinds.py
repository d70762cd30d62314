"""The kernels compiled for each right-hand side kind (``dlcc.rate_kinds``)."""

from __future__ import annotations

import os
import subprocess
import sys


def test_a_kernel_made_for_one_right_hand_side_kind_compiles_that_right_hand_side_alone(tmp_path):
    """A ``ByRateKind`` kernel calls its kind's right-hand side alone: a kernel that branched on the kind at run
    time compiled all three into each call site (the paper's law's first run compiled in 97 s instead of 40 s,
    measured). In a fresh interpreter (no dispatcher typed yet), a new family's kernel for the paper's law types
    ``linearized_rate`` and neither of the other two, and gives its result, called directly or through the
    family. And every kernel of the package evaluates the arm through ``stage_rate`` alone, bound to its kind's
    right-hand side, never a rate by name (DOP853's first evaluation once called ``system_rate``, which compiled
    it into every DOP853 kernel)."""
    (tmp_path / "one_kind.py").write_text(
        "from dlcc.rate_kinds import ByRateKind, stage_rate\n\n\n"
        "def _rate_into(mode, t, t_ref, y, law, arm, payload, work, dy):\n"
        "    stage_rate(mode, t, t_ref, y, law, arm, payload, work, dy)\n\n\n"
        "rate_into = ByRateKind(_rate_into, law_arg=4)\n")
    code = """
import numpy as np
from one_kind import rate_into
from dlcc.case import load_case
from dlcc.control import linearized_rate, make_work
from dlcc.rate_kinds import RATE_LINEARIZED, RATES
from dlcc.controllers import control_law
from dlcc.problem import build_problem

case, text = load_case("case1")
problem = build_problem(case, text)
arm = problem.arm_with_payload(0.5)
law = control_law(problem, arm, 0.5)
row = problem.reference_rows(3)[1]
y = np.full(2 * (arm.n_q - 2), 1e-3)
args = (0, 0.1, row, y, law, arm.arrays, arm.arrays.payload)
direct, through, expected = np.empty_like(y), np.empty_like(y), np.empty_like(y)
rate_into.kernel(RATE_LINEARIZED)(*args, make_work(arm.n_q), direct)
rate_into(*args, make_work(arm.n_q), through)
linearized_rate(*args, make_work(arm.n_q), expected)
assert np.array_equal(direct, expected) and np.array_equal(through, expected)
print([len(rate.overloads) for rate in RATES])
"""
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600, cwd=tmp_path,
                          env={**os.environ, "PYTHONPATH": os.pathsep.join([str(tmp_path), *sys.path])})
    assert done.returncode == 0, done.stderr
    assert done.stdout.split("\n")[-2] == "[0, 1, 0]"  # RATES: system, linearized, measured
    from dlcc.exponential import exprb43
    from dlcc.integrator import closed_loop_outputs, dop853, dopri5
    from dlcc.rate_kinds import RATES, flexural_jacobian

    rates = {"system_rate", "measured_rate", "linearized_rate", "closed_loop_rate"}
    for family in (exprb43, dop853, dopri5, closed_loop_outputs, flexural_jacobian):
        for kind, rate in enumerate(RATES):
            kernel = family.kernel(kind).py_func
            names = set(kernel.__code__.co_names)
            assert "stage_rate" in names and not names & rates, kernel.__qualname__
            assert kernel.__globals__["stage_rate"] is rate, kernel.__qualname__
