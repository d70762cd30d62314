"""Numerical check of the internal (zero) dynamics under the control law (paper section 3-2, eq. 12).

The paper argues stability of the flexural dynamics qualitatively. Here the closed loop is linearized
in the flexural states (q_f, q̇_f) along a simulated run, the joints held on their simulated values,
by central differences of the right-hand side; the eigenvalues of that (2 n_f × 2 n_f) matrix are
computed at sample instants. Frozen-time eigenvalues of a time-varying system are no proof either
way, so the measured growth of the flexural amplitude is reported beside them. A run is flagged
when the largest real part would at least double an amplitude over the run (max Re λ · T > ln 2),
when the amplitude in the last quarter of the path exceeds twice that of the first quarter, or when
the run diverged.

The check is the paper's, of its own law: under the partial feedback linearization the joints follow θ_d
whatever the links do, so the flexural states alone are the internal dynamics. Under the joint-PD controllers
(:mod:`dlcc.controllers`) the links move the joints back, and the block of the Jacobian for the flexural states
is not a dynamics of its own: on case 1 under ``joint_pd`` it has Re λ = 3.3 /s, which would flag an amplitude
that grows by 1.01 over the path. Their loops are passive from τ to θ̇ (docs/controllers.md), and
:func:`applies_to` leaves them out.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dlcc.control import MODES, make_work
from dlcc.problem import Problem
from dlcc.rate_kinds import flexural_jacobian
from dlcc.simulation import SimulationResult, TorqueSource, run_law


@dataclass(frozen=True)
class InternalDynamics:
    """Eigenvalue and amplitude summary of the flexural dynamics of one run.

    Attributes
    ----------
    max_real_eigenvalue_per_s : float
        Largest real part of the frozen-time eigenvalues [1/s] (0 for undamped, < 0 with damping).
    time_of_max_s : float
    max_frequency_hz : float
        Largest |Im λ| / 2π seen (the fastest internal mode).
    peak_tip_deflection_m : list of float
        Per link.
    growth_ratio : float
        Peak |flexural tip deflection| in the last quarter over the first quarter of the run.
    growing : bool
        Flagged as growing (see module docstring).
    """

    max_real_eigenvalue_per_s: float
    time_of_max_s: float
    max_frequency_hz: float
    peak_tip_deflection_m: list[float]
    growth_ratio: float
    growing: bool


def applies_to(problem: Problem, run: SimulationResult) -> bool:
    """Whether ``run`` has internal dynamics in the paper's sense (module docstring): an analytic run, closed
    under the paper's law, or open loop on the analytic model."""
    if run.engine != "analytic" or not run.completed:
        return False
    return run.control != TorqueSource.CLOSED_LOOP or problem.case.control.type == "feedback_linearization"


def internal_dynamics(problem: Problem, run: SimulationResult, n_samples: int = 40) -> InternalDynamics:
    """Linearize the closed loop of ``run`` in its flexural states at ``n_samples`` instants."""
    plant = problem.arm_with_payload(run.payload_kg)
    n = plant.n_q
    m_u = n - 2
    fl = plant.flexural_index
    nf = len(fl)
    fl_state = np.concatenate([fl - 2, m_u + fl - 2])  # positions of (q_f, q̇_f) in y
    work = make_work(n)
    mode = MODES["closed_loop"] if run.control == "closed_loop" else MODES["rigid_feedforward"]
    law = run_law(problem, plant, run.controller_payload_kg, mode)
    worst, t_worst, fmax = -np.inf, 0.0, 0.0
    rows = problem.reference_rows()
    for i in np.linspace(0, len(run.t_s) - 1, n_samples).astype(int):
        ref = rows[i]
        y = np.concatenate([run.q[i, 2:], run.qd[i, 2:]])
        jac = np.empty((2 * nf, 2 * nf))
        flexural_jacobian(mode, float(run.t_s[i]), ref, y, law, plant.arrays, work, fl_state, jac)
        eig = np.linalg.eigvals(jac)
        if eig.real.max() > worst:
            worst, t_worst = float(eig.real.max()), float(run.t_s[i])
        fmax = max(fmax, float(np.abs(eig.imag).max() / (2 * np.pi)))
    tips = np.abs(run.q[:, [plant.link_flex_slice(j).stop - 2 for j in range(plant.n_links)]])
    quarter = max(1, len(run.t_s) // 4)
    first, last = tips[:quarter].max(), tips[-quarter:].max()
    growth = float(last / first) if first > 0 else float("inf")
    duration = float(run.t_s[-1] - run.t_s[0])
    growing = bool(worst * duration > np.log(2.0) or growth > 2.0 or not run.completed)
    return InternalDynamics(worst, t_worst, fmax, tips.max(axis=0).tolist(), growth, growing)
