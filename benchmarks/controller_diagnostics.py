"""Diagnostics behind docs/controllers.md: closed-loop eigenvalues and tip-rate agreement.

    python benchmarks/controller_diagnostics.py eigenvalues [--case case1]
    python benchmarks/controller_diagnostics.py tip-rates

* ``eigenvalues``: frozen-time eigenvalues of the analytic closed loop at the path's start (initial load, 1 element,
  reference accelerations set to zero), by central differences of the state derivative, under ``joint_pd`` and
  ``fe_feedforward_pd`` (the same feedback, so the same eigenvalues): the complex pairs (frequency, damping ratio)
  and the real ones.
* ``tip-rates``: under ``joint_pd`` on every case, RMS of each link's tip deflection and of its rate, analytic
  against MuJoCo (the default link model), and their correlation (what a tip-rate feedback would see).

The composite controller's fast-gain scan that this script also ran is in the history (commit a0e9dd5).
"""

from __future__ import annotations

import argparse

import numpy as np

from dlcc.case import load_case, with_controller
from dlcc.control import make_work, system_step
from dlcc.problem import build_problem
from dlcc.simulation import run_law, simulate
from mujoco_sim.simulate import simulate_mujoco


def eigenvalues(case: str) -> None:
    base, text = load_case(case)
    for name in ("joint_pd", "fe_feedforward_pd"):
        c, t = with_controller(base, text, name)
        p = build_problem(c, t)
        m = c.dlcc.initial_payload_kg
        plant = p.arm_with_payload(m)
        law = run_law(p, plant, m)
        n, nj = plant.n_q, plant.n_links
        work = make_work(n)
        ref = p.reference_rows(1)[0].copy()
        ref[4:6] = 0.0
        ref[6 + 2 * nj:] = 0.0
        y = np.zeros(2 * (n - 2))
        y[plant.theta_index - 2] = p.joint_ref[0, 0]
        jac = np.empty((len(y), len(y)))
        for k in range(len(y)):
            yp, ym = y.copy(), y.copy()
            yp[k] += 1e-7
            ym[k] -= 1e-7
            jac[:, k] = (system_step(0, 0.0, ref, yp, law, plant.arrays, work)[0]
                         - system_step(0, 0.0, ref, ym, law, plant.arrays, work)[0]) / 2e-7
        ev = np.linalg.eigvals(jac)
        pairs = sorted(ev[ev.imag > 1e-6], key=abs)
        real = np.sort(ev[np.abs(ev.imag) <= 1e-6].real)
        print(f"{case} {name}: pairs " + ", ".join(f"{abs(e) / 2 / np.pi:.2f} Hz (zeta {-e.real / abs(e):.3f})"
                                                   for e in pairs))
        print(f"{case} {name}: real " + ", ".join(f"{x:.4g} /s" for x in real))


def tip_rates() -> None:
    for case in ("case1", "case2", "case3"):
        c, t = with_controller(*load_case(case), "joint_pd")
        p = build_problem(c, t)
        m = c.dlcc.initial_payload_kg
        a, r = simulate(p, m), simulate_mujoco(p, m)
        k = len(r.t_s)
        for i in range(p.arm.n_links):
            ti = p.arm.link_flex_slice(i).stop - 2
            qa, qm, va, vm = a.q[:k, ti], r.q[:k, ti], a.qd[:k, ti], r.qd[:k, ti]
            rms = lambda x: float(np.sqrt(np.mean(x**2)))  # noqa: E731
            print(f"{case} link {i + 1}: deflection RMS {rms(qa) * 1e3:.4f} / {rms(qm) * 1e3:.4f} mm, rate RMS "
                  f"{rms(va):.4f} / {rms(vm):.4f} m/s (analytic / MuJoCo), rate correlation "
                  f"{np.corrcoef(va, vm)[0, 1]:.3f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("what", choices=("eigenvalues", "tip-rates"))
    ap.add_argument("--case", default="case1")
    args = ap.parse_args()
    if args.what == "eigenvalues":
        eigenvalues(args.case)
    else:
        tip_rates()


if __name__ == "__main__":
    main()
