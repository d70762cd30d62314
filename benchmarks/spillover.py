"""Feedback linearization (eq. 9) with a controller model coarser than the plant: no MuJoCo involved.

The plant is the analytic arm with ``--plant`` elements per link, the controller the same arm with
``--controller`` elements; the controller's flexural coordinates are a least-squares fit of its
Hermite shapes to the plant's deflection at 50 points per link plus the tip slope (as on MuJoCo).
With equal resolutions the joints follow θ_d exactly; with a coarser controller the loop is unstable
(spillover of the unmodelled flexural modes): 3 rad of joint error in 4 ms without hubs, exponential
growth (3.5x per 4 ms) with 0.5 kg m^2 hubs.

    python benchmarks/spillover.py --plant 4 --controller 2 [--hub-inertia 0.5] [--duration 0.1]
"""

from __future__ import annotations

import argparse
import tomllib

import numpy as np
from scipy.integrate import solve_ivp

from dlcc.case import parse_case, resolve_case_path
from dlcc.control import closed_loop_step, make_work, plant_acceleration
from dlcc.controllers import control_law
from dlcc.problem import build_problem
from fem_model.beam import deflection_along
from fem_model.dynamics import dynamics_kernel
from mujoco_sim.simulate import reference_rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--plant", type=int, default=4)
    ap.add_argument("--controller", type=int, default=2)
    ap.add_argument("--hub-inertia", type=float, default=0.0, help="hub inertia of both joints [kg m^2]")
    ap.add_argument("--duration", type=float, default=0.1)
    args = ap.parse_args()
    data = tomllib.loads(resolve_case_path("case1").read_text())
    for link in data["links"]:
        link["hub_inertia_kg_m2"] = args.hub_inertia
    case = parse_case(data)
    pp = build_problem(case, n_elements=args.plant)
    ap_, ac = pp.arm_with_payload(0.5), build_problem(case, n_elements=args.controller).arm_with_payload(0.5)
    fits = []
    for i, spec in enumerate(ap_.links):
        x = np.linspace(0, spec.length_m, 51)[1:]
        rows = []
        for arm in (ap_, ac):
            ne = arm.links[i].n_elements
            slope = np.zeros((1, 2 * ne))
            slope[0, -1] = spec.length_m / 50
            rows.append(np.vstack([deflection_along(np.eye(2 * ne), spec.length_m, ne, x).T, slope]) @ arm.bases[i])
        fits.append(np.linalg.pinv(rows[1]) @ rows[0])
    n_p, n_c = ap_.n_q, ac.n_q
    work_p, work_c = make_work(n_p), make_work(n_c)
    law_c = control_law(build_problem(case, n_elements=args.controller), ac, 0.5)

    def to_controller(v: np.ndarray) -> np.ndarray:
        out = np.zeros(n_c)
        out[:2] = v[:2]
        for i in range(ap_.n_links):
            out[ac.theta_index[i]] = v[ap_.theta_index[i]]
            out[ac.link_flex_slice(i)] = fits[i] @ v[ap_.link_flex_slice(i)]
        return out

    def rhs(t: float, y: np.ndarray) -> np.ndarray:
        ref = reference_rows(pp, np.array([t]))[0]
        q, qd = np.zeros(n_p), np.zeros(n_p)
        q[:2], qd[:2], q[2:], qd[2:] = ref[:2], ref[2:4], y[: n_p - 2], y[n_p - 2:]
        yc = np.concatenate([to_controller(q)[2:], to_controller(qd)[2:]])
        _, tau = closed_loop_step(t, ref, yc, law_c, ac.arrays, ac.arrays.payload, work_c)
        dynamics_kernel(q, qd, ap_.arrays, ap_.arrays.payload, work_p.mass, work_p.bias, work_p.jac, work_p.ee,
                        work_p.frame)
        plant_acceleration(work_p.mass, work_p.bias, ref[4], ref[5], tau, ap_.theta_index, work_p.qdd, work_p)
        return np.concatenate([qd[2:], work_p.qdd[2:]])

    y0 = np.zeros(2 * (n_p - 2))
    y0[ap_.theta_index - 2] = pp.joint_ref[0, 0]
    grid = np.linspace(0, args.duration, 6)
    try:
        sol = solve_ivp(rhs, (0, args.duration), y0, rtol=1e-7, atol=1e-9, t_eval=grid)
        print(f"plant {args.plant} el., controller {args.controller} el., hub {args.hub_inertia} kg m^2: "
              f"{sol.message}")
        for k, t in enumerate(sol.t):
            err = sol.y[ap_.theta_index - 2, k] - pp.joint_ref[int(round(t / 5e-4)), 0]
            print(f"  t = {t:.3f} s  joint-angle error {err}")
    except (ZeroDivisionError, FloatingPointError) as err:
        print(f"plant {args.plant} el., controller {args.controller} el.: the closed loop blew up ({err})")


if __name__ == "__main__":
    main()
