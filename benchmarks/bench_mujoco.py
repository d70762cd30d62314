"""MuJoCo cross-check benchmark: wall time per simulated second and resolution convergence.

    python benchmarks/bench_mujoco.py                 # timing, every case, default settings
    python benchmarks/bench_mujoco.py --convergence   # case 1: segments 10/20/40, time step, elements

Each line replays the analytic closed-loop torques of the initially loaded run on MuJoCo (the
comparison that isolates the models from the controller) and prints peak deviation, deviation
NRMSE against the analytic run and wall time. Timings on this 2-core VM drift by ±20 %.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from dlcc.case import load_case
from dlcc.problem import build_problem
from dlcc.simulate import simulate
from mujoco_sim import settings_for
from mujoco_sim.rod import cantilever_frequency_hz
from mujoco_sim.simulate import simulate_mujoco


def compare(name: str, elements: int, segments: int | None = None, timestep: float | None = None) -> None:
    case, text = load_case(name)
    problem = build_problem(case, text, n_elements=elements)
    m = case.dlcc.initial_payload_kg
    t = time.perf_counter()
    a = simulate(problem, m)
    t_a = time.perf_counter() - t
    s = settings_for(case, segments_per_link=segments, timestep_s=timestep)
    r = simulate_mujoco(problem, m, s, control="torque_replay", torque_source=a)
    k = len(r.t_s)
    da, dm = a.deviation_m[:k], r.deviation_m
    nrmse = np.sqrt(np.mean(np.sum((da - dm) ** 2, axis=1))) / a.peak_deviation_m
    print(f"{name} el={elements} seg={s.segments_per_link:3d} h={s.timestep_s:.0e}: peak analytic "
          f"{a.peak_deviation_m * 1e3:7.3f} mm MuJoCo {r.peak_deviation_m * 1e3:7.3f} mm "
          f"({r.peak_deviation_m / a.peak_deviation_m - 1:+.1%}), NRMSE {nrmse:.3f}, base error "
          f"{r.extras['base_tracking_error_m']:.1e} m | wall per simulated s: analytic "
          f"{t_a / problem.duration_s:.3f} s, MuJoCo {r.extras['wall_time_per_sim_s']:.2f} s", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--convergence", action="store_true")
    args = ap.parse_args()
    if args.convergence:
        case, _ = load_case("case1")
        for seg in (10, 20, 40):
            f = cantilever_frequency_hz(case.links[0], settings_for(case, segments_per_link=seg))
            print(f"rod, {seg} segments: first clamped frequency {f:.3f} Hz")
        for seg, h in ((10, 1e-4), (10, 5e-5), (10, 2e-5), (20, 5e-5), (40, 5e-5)):
            compare("case1", 4, seg, h)
        for el in (1, 2):
            compare("case1", el)
        return
    for name in ("case1", "case2", "case3"):
        compare(name, 1)


if __name__ == "__main__":
    main()
