"""MuJoCo cross-check benchmark: wall time per simulated second and resolution convergence.

    python benchmarks/bench_mujoco.py                              # every case, MuJoCo at its defaults,
                                                                   # analytic model with 1 element per link
    python benchmarks/bench_mujoco.py --convergence [--out DIR]   # case 1: segments, time step, elements
    python benchmarks/bench_mujoco.py --table [--cases ...]       # link model x segments x time step, every case
    python benchmarks/bench_mujoco.py --loop-overhead             # Python of the measured-state closed loop

Each line runs MuJoCo on the initially loaded case with joint servos along θ_d (the ideal closed loop,
``--control joint_servo``, default) or with the analytic closed-loop torques replayed
(``--control torque_replay``), and prints peak deviation, deviation NRMSE against the analytic closed
loop, torque NRMSE and wall time per simulated second. ``--convergence`` also writes
``DIR/mujoco_convergence.png`` (default DIR = docs/figures). Timings on the 2-core VM drift by ±20 %.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from dlcc.case import load_case
from dlcc.problem import build_problem
from dlcc.simulation import SimulationResult, simulate
from mujoco_sim import settings_for
from mujoco_sim.rod import cantilever_frequency_hz
from mujoco_sim.simulate import simulate_mujoco


def compare(name: str, elements: int, control: str, segments: int | None = None, timestep: float | None = None,
            link_model: str | None = None) -> tuple[str, SimulationResult, SimulationResult]:
    case, text = load_case(name)
    problem = build_problem(case, text, n_elements=elements)
    m = case.dlcc.initial_payload_kg
    t = time.perf_counter()
    a = simulate(problem, m)
    t_a = time.perf_counter() - t
    s = settings_for(case, segments_per_link=segments, timestep_s=timestep, link_model=link_model)
    r = simulate_mujoco(problem, m, s, control=control, torque_source=a)
    k = len(r.t_s)
    da, dm = a.deviation_m[:k], r.deviation_m
    nrmse = np.sqrt(np.mean(np.sum((da - dm) ** 2, axis=1))) / a.peak_deviation_m
    tau = np.sqrt(np.mean((a.torque_nm[:k] - r.torque_nm) ** 2, axis=0)) / np.abs(a.torque_nm[:k]).max(axis=0)
    label = f"{name} {control} el={elements} seg={s.segments_per_link} h={s.timestep_s:.0e}"
    print(f"{label}: peak analytic {a.peak_deviation_m * 1e3:7.3f} mm MuJoCo {r.peak_deviation_m * 1e3:7.3f} mm "
          f"({r.peak_deviation_m / a.peak_deviation_m - 1:+.1%}), NRMSE {nrmse:.3f}, torque NRMSE "
          f"{' '.join(f'{x:.3f}' for x in tau)}, base error {r.extras['base_tracking_error_m']:.1e} m | wall per "
          f"simulated s: analytic {t_a / problem.duration_s:.3f} s, MuJoCo {r.extras['wall_time_per_sim_s']:.2f} s",
          flush=True)
    return label, a, r


def convergence(control: str, out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from dlcc.plots import save_figure

    case, _ = load_case("case1")
    for seg in (10, 20, 40):
        f = cantilever_frequency_hz(case.links[0], settings_for(case, segments_per_link=seg))
        print(f"rod, {seg} segments: first clamped frequency {f:.3f} Hz")
    fig, axes = plt.subplots(3, 1, figsize=(9, 9), sharex=True)
    groups = ((0, "segments (h = 5e-5 s)", [(4, 10, 5e-5), (4, 20, 5e-5), (4, 40, 5e-5)]),
              (1, "time step (10 segments)", [(4, 10, 5e-5), (4, 10, 2e-5), (4, 10, 1e-5)]),
              (2, "analytic elements (MuJoCo at the defaults)", [(1, None, None), (2, None, None), (4, None, None)]))
    for row, title, runs in groups:
        ax = axes[row]
        for i, (el, seg, h) in enumerate(runs):
            label, a, r = compare("case1", el, control, seg, h)
            if i == 0 or row == 2:
                ax.plot(a.t_s, a.deviation_norm_m * 1e3, "k-" if row < 2 else f"C{i}-", lw=0.8,
                        label=f"analytic, {el} el." if row == 2 or i == 0 else None)
            ax.plot(r.t_s, r.deviation_norm_m * 1e3, "--", color=f"C{i}", lw=0.8,
                    label="MuJoCo, " + label.split(" ", 2)[2])
        ax.set_title(title, fontsize=9)
        ax.set_ylabel("|tip deviation| [mm]")
        ax.legend(fontsize=7, ncol=2)
    axes[-1].set_xlabel("t [s]")
    fig.suptitle(f"case 1, 0.5 kg: analytic closed loop vs MuJoCo ({control})")
    out.mkdir(parents=True, exist_ok=True)
    print(f"wrote {save_figure(fig, out / 'mujoco_convergence.png')}")


#: (link model, integrator, segments per link, time step [s]) of the accuracy/cost table.
TABLE_SETTINGS = [("flex", "discrete", 10, 2e-5),
                  ("hinge_chain", "discrete", 10, 1e-5), ("hinge_chain", "discrete", 20, 1e-5),
                  ("hinge_chain", "implicitfast", 6, 5e-5), ("hinge_chain", "implicitfast", 8, 2.5e-5),
                  ("hinge_chain", "implicitfast", 10, 2.5e-5), ("hinge_chain", "implicitfast", 10, 1e-5),
                  ("hinge_chain", "implicitfast", 20, 5e-6)]


def table(cases: list[str]) -> None:
    """Markdown table: every setting of :data:`TABLE_SETTINGS` on every case, no load and initial load, against the
    analytic closed loop on ``dlcc validate``'s model (8 elements reduced below 1000 Hz; at the case's tolerances,
    not the validation's tighter ones) (the ideal closed loop, joint servos along θ_d)."""
    from mujoco_sim.validate import ANALYTIC_CUTOFF_HZ, ANALYTIC_ELEMENTS, Comparison

    print("| case | payload | link model | integrator | segments | h [s] | peak deviation | deviation NRMSE | "
          "torque NRMSE | wall / simulated s |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for name in cases:
        case, text = load_case(name)
        problem = build_problem(case, text, n_elements=ANALYTIC_ELEMENTS, component_cutoff_hz=ANALYTIC_CUTOFF_HZ)
        for m in (0.0, case.dlcc.initial_payload_kg):
            a = simulate(problem, m)
            for link_model, integrator, segments, h in TABLE_SETTINGS:
                s = settings_for(case, segments_per_link=segments, timestep_s=h, link_model=link_model,
                                 integrator=integrator)
                r = simulate_mujoco(problem, m, s, control="joint_servo")
                met = Comparison("x", m, a, r).metrics()
                print(f"| {name} | {m:g} kg | {link_model} | {integrator} | {s.segments_per_link} | {h:g} | "
                      f"{met['peak_deviation_rel']:+.1%} | {met['deviation_nrmse']:.3f} | "
                      f"{max(met['torque_nrmse']):.3f} | {r.extras['wall_time_per_sim_s']:.2f} s |", flush=True)


def loop_overhead(duration_s: float = 0.4) -> None:
    """Wall time of the paper's controller on MuJoCo (the Python step loop, case 1 at no load, the 8-element model
    reduced below 1000 Hz as controller) against the time spent inside ``mujoco.mj_step`` itself, best of 5."""
    import mujoco

    from mujoco_sim.validate import ANALYTIC_CUTOFF_HZ, ANALYTIC_ELEMENTS

    case, text = load_case("case1")
    problem = build_problem(case, text, n_elements=ANALYTIC_ELEMENTS, component_cutoff_hz=ANALYTIC_CUTOFF_HZ)
    settings = settings_for(case)
    simulate_mujoco(problem, 0.0, settings, duration_s=0.05)  # compile and warm up
    step, inside = mujoco.mj_step, [0.0]

    def timed_step(m, d, n=1):
        t = time.perf_counter()
        step(m, d, n)
        inside[0] += time.perf_counter() - t

    mujoco.mj_step = timed_step
    try:
        runs = []
        for _ in range(5):
            inside[0] = 0.0
            t = time.perf_counter()
            r = simulate_mujoco(problem, 0.0, settings, duration_s=duration_s)
            runs.append((time.perf_counter() - t, inside[0]))
    finally:
        mujoco.mj_step = step
    wall, stepping = min(runs)
    print(f"case1 closed loop ({r.status}, {duration_s:g} s, h = {settings.timestep_s:g} s, {settings.integrator}): "
          f"{wall:.4f} s in all, {stepping:.4f} s in mj_step: Python {wall / stepping - 1:+.1%} over the steps")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--convergence", action="store_true")
    ap.add_argument("--control", default="joint_servo", choices=("joint_servo", "torque_replay"))
    ap.add_argument("--out", type=Path, default=Path("docs/figures"))
    ap.add_argument("--table", action="store_true", help="accuracy/cost table of the MuJoCo link models")
    ap.add_argument("--cases", nargs="+", default=["case1", "case2", "case3"])
    ap.add_argument("--loop-overhead", action="store_true", help="Python of the measured-state closed loop")
    args = ap.parse_args()
    if args.loop_overhead:
        loop_overhead()
        return
    if args.table:
        table(args.cases)
        return
    if args.convergence:
        convergence(args.control, args.out)
        return
    for name in ("case1", "case2", "case3"):
        compare(name, 1, args.control)


if __name__ == "__main__":
    main()
