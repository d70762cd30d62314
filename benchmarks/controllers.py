"""Robustness table of every controller on the shipped cases (issue 12, point 3), as markdown on stdout.

For each case and controller, at the case's initial load:

* the controller on its own 1-element model;
* the analytic arm with ``--plant`` elements per link as the plant, the controller from the 1-element problem;
* the controller's payload off by −20 % and +20 %;
* with ``--mujoco``, the same law on MuJoCo's measured state, compared with the analytic closed loop
  (deviation NRMSE, peak deviation difference);
* with ``--dlcc``, the DLCC study (paper method and exact search) on the analytic model.

    python benchmarks/controllers.py [--cases case1 case2 case3] [--plant 4] [--duration S] [--mujoco] [--dlcc]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from dlcc.case import load_case, with_controller
from dlcc.controllers import BY_NAME
from dlcc.problem import build_problem
from dlcc.simulate import simulate


def _joint_error_mrad(problem, run, theta_index) -> float:
    k = len(run.t_s)
    return 1e3 * float(np.abs(run.q[:, theta_index] - problem.joint_ref[:k, 0]).max())


def _cell(problem, run, theta_index) -> str:
    if not run.completed:
        return f"**{run.status}** at t = {run.t_s[-1]:.3g} s"
    return f"{run.peak_deviation_m * 1e3:.2f} mm / {_joint_error_mrad(problem, run, theta_index):.2f} mrad"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", nargs="+", default=["case1", "case2", "case3"])
    ap.add_argument("--plant", type=int, default=4, help="elements per link of the finer plant")
    ap.add_argument("--duration", type=float, default=None, help="shorten every case (s)")
    ap.add_argument("--mujoco", action="store_true", help="also run the law on MuJoCo")
    ap.add_argument("--dlcc", action="store_true", help="also compute the DLCC (paper method and exact)")
    args = ap.parse_args()
    head = ("| case | controller | own model | plant " + str(args.plant) + " el. | payload −20 % | payload +20 % |"
            + (" MuJoCo peak / NRMSE |" if args.mujoco else "") + (" C m_e / (1+C) m_e / exact [kg] |" if args.dlcc
                                                                  else ""))
    print("peak tip deviation / peak joint error at the initial load\n")
    print(head)
    print("|" + "---|" * (head.count("|") - 1))
    for name in args.cases:
        base, text = load_case(name)
        for controller in BY_NAME:
            case, _ = with_controller(base, text, controller)
            if args.duration:
                case = case.model_copy(update={"path": case.path.model_copy(update={"duration_s": args.duration})})
            p = build_problem(case, n_elements=1)
            fine = build_problem(case, n_elements=args.plant)
            m = case.dlcc.initial_payload_kg
            t0 = time.perf_counter()
            own = simulate(p, m)
            plant = simulate(p, m, arm=fine.arm_with_payload(m)) if controller != "feedback_linearization" else None
            low, high = (simulate(p, m, controller_payload_kg=f * m) for f in (0.8, 1.2))
            th = p.arm.theta_index
            row = [name, controller, _cell(p, own, th),
                   "n/a (needs a model as fine as the plant: benchmarks/spillover.py)" if plant is None
                   else _cell(p, plant, fine.arm.theta_index), _cell(p, low, th), _cell(p, high, th)]
            if args.mujoco:
                from mujoco_sim.simulate import simulate_mujoco
                from mujoco_sim.validate import Comparison

                r = simulate_mujoco(p, m)
                met = Comparison("initial_load", m, own, r).metrics()
                row.append(f"{r.status}: {met['peak_deviation_rel']:+.1%} / {met['deviation_nrmse']:.3f}")
            if args.dlcc:
                from dlcc.study import run_study

                s = run_study(p)
                c = s.coefficients
                ex = s.exact.payload_kg if s.exact is not None else float("nan")
                row.append(f"{c.dlcc_as_printed_kg:.3f} / {c.dlcc_additional_kg:.3f} / {ex:.3f} ({s.status})")
            print("| " + " | ".join(row) + f" |  <!-- {time.perf_counter() - t0:.0f} s -->", flush=True)


if __name__ == "__main__":
    main()
