"""Controller payload mismatch: what the gains λ1, λ2 of eq. 10 do when the controller's model is wrong.

A real controller seldom knows its payload. :func:`mismatch_study` runs the arm carrying the case's
initial payload m_e under the feedback-linearization controller whose model assumes another payload,
for several gain pairs, and records whether the joints still follow θ_d and at what cost in tip
deviation and torque. With a matched model, eq. 9 makes θ̈ = ν exactly and the gains act only on
initial errors; with a mismatched one the residual of the cancellation drives the joints, and only
the gains pull them back.
"""

from __future__ import annotations

import copy
import os
from dataclasses import dataclass

import numpy as np

from dlcc.case import parse_case
from dlcc.parallel import thread_map
from dlcc.problem import build_problem
from dlcc.simulation import simulate

#: Gain pairs (λ1 [1/s], λ2 [1/s²]) studied: the paper's, and two stiffer pairs with ζ = 1 (λ1² = 4 λ2).
GAINS = ((1.1, 0.1), (10.0, 25.0), (40.0, 400.0))
#: Payloads the controller assumes, as fractions of the payload carried.
ASSUMED_FRACTIONS = (0.0, 0.5, 0.9, 1.0, 1.1, 2.0)


@dataclass(frozen=True)
class MismatchRow:
    """One run: gains, payload carried and assumed, and what happened."""

    lambda1: float
    lambda2: float
    carried_kg: float
    assumed_kg: float
    status: str
    message: str
    end_time_s: float
    peak_joint_error_rad: float
    peak_deviation_m: float
    peak_torque_usage: float


def mismatch_study(case_data: dict, gains=GAINS, fractions=ASSUMED_FRACTIONS,
                   workers: int | None = None) -> list[MismatchRow]:
    """Run the gain × assumed-payload grid on a case given as a dict (the parsed TOML).

    The carried payload is the case's ``dlcc.initial_payload_kg``; the case's own gains are replaced. The runs
    are independent: they go on ``workers`` threads (default: the CPU count; the compiled integrator releases the
    GIL), the rows in the order of ``gains``, then ``fractions``.
    """
    problems = []
    for lam1, lam2 in gains:
        data = copy.deepcopy(case_data)
        data["control"] = {"lambda1": lam1, "lambda2": lam2}
        problems.append(((lam1, lam2), build_problem(parse_case(data, "mismatch study"))))
    grid = [(lam, problem, f) for lam, problem in problems for f in fractions]

    def row(item: tuple) -> MismatchRow:
        (lam1, lam2), problem, f = item
        carried = problem.case.dlcc.initial_payload_kg
        r = simulate(problem, carried, controller_payload_kg=f * carried)
        k = len(r.t_s)
        th = problem.arm.theta_index
        err = np.abs(r.q[:, th] - problem.joint_ref[:k, 0, :]).max()
        return MismatchRow(lam1, lam2, carried, f * carried, r.status, r.message, float(r.t_s[-1]), float(err),
                           r.peak_deviation_m, float(r.torque_usage.max()))

    return thread_map(row, grid, workers or os.cpu_count() or 1)


def mismatch_markdown(rows: list[MismatchRow], accuracy_bound_m: float) -> list[str]:
    """A Markdown table of :func:`mismatch_study` rows."""
    md = ["| λ1 [1/s] | λ2 [1/s²] | assumed / carried | outcome | peak joint error [rad] | peak deviation [mm] | "
          "peak torque usage |", "|---|---|---|---|---|---|---|"]
    for r in rows:
        frac = r.assumed_kg / r.carried_kg if r.carried_kg else float("nan")
        outcome = ("completed" + ("" if r.peak_deviation_m <= accuracy_bound_m else ", over the accuracy bound")
                   if r.status == "completed" else f"diverged at t = {r.end_time_s:.3g} s")
        md.append(f"| {r.lambda1:g} | {r.lambda2:g} | {frac:.1f} | {outcome} | {r.peak_joint_error_rad:.2e} | "
                  f"{r.peak_deviation_m * 1e3:.2f} | {r.peak_torque_usage:.3f} |")
    return md
