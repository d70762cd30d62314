"""Wall-time benchmark and convergence study (not a test: run by hand, report the figures).

    python benchmarks/bench.py            # timings of one simulation and of `dlcc run` per case
    python benchmarks/bench.py --convergence   # tolerance study of cases 1-3, element-count convergence of case 1
    python benchmarks/bench.py --reduction     # component-mode reduction against the full 8-element model
    python benchmarks/bench.py --clamped-free  # why not the lowest clamped-free modes instead
    python benchmarks/bench.py --models case1 --controller joint_pd   # one run: full 4 elements vs reduced 8
    python benchmarks/bench.py --kernels      # cost of one dynamics-kernel call and one right-hand side, and a run
    python benchmarks/bench.py --runs [--controller joint_pd]   # one run at m_e per case and model (docs/speed.md)
    python benchmarks/bench.py --stiffness    # how far the peaks move with every link's stiffness, against the mesh
    python benchmarks/bench.py --stability    # both integrators on an undamped mode: stability limit, loss per step
    python benchmarks/bench.py --damping      # the reduced 4-element model against the full 8-element, by link damping
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import time
from functools import partial

from dlcc.capacity import verify
from dlcc.case import load_case
from dlcc.problem import build_problem
from dlcc.simulation import simulate
from dlcc.study import run_study


def _time(fn, repeat: int) -> tuple[float, float]:
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times), statistics.median(times)


def timings() -> None:
    for name in ("case1", "case2", "case3"):
        case, text = load_case(name)
        problem = build_problem(case, text)
        simulate(problem, 0.5)  # compile / warm the numba cache
        m_e = case.dlcc.initial_payload_kg
        best, med = _time(lambda p=problem, m=m_e: simulate(p, m), 5)
        r = simulate(problem, case.dlcc.initial_payload_kg)
        study_best, study_med = _time(lambda p=problem: run_study(p, exact=True), 3)
        s = run_study(problem, exact=True)
        n_sims = len(s.runs) - 1 + (len(s.exact.evaluations) if s.exact else 0)
        print(f"{name}: one simulation {best:.3f} s (median {med:.3f}), {r.n_rhs} rhs evaluations, "
              f"{case.path.duration_s} s simulated; full study {study_best:.2f} s (median {study_med:.2f}) "
              f"with {n_sims} simulations")


def _with_integration(case, method: str, rtol: float, atol: float):
    return case.model_copy(update={"simulation": case.simulation.model_copy(
        update={"method": method, "rtol": rtol, "atol": atol})})


#: (method, rtol, atol) of the tolerance study; atol is in metres and m/s (and rad, rad/s) of the state
TOLERANCES = [("dopri5", 1e-6, 1e-8), ("dopri5", 1e-7, 1e-9), ("dopri5", 1e-8, 1e-10),
              ("dop853", 1e-5, 1e-7), ("dop853", 1e-6, 1e-8), ("dop853", 1e-7, 1e-9), ("dop853", 1e-8, 1e-10),
              ("exprb43", 1e-4, 1e-6), ("exprb43", 1e-5, 1e-7), ("exprb43", 1e-6, 1e-8), ("exprb43", 1e-7, 1e-9)]


def convergence() -> None:
    """Tolerance study of the integrators against DOP853 at rtol 1e-12, then the element-count study."""
    import numpy as np

    for name in ("case1", "case2", "case3"):
        case, text = load_case(name)
        m_e = case.dlcc.initial_payload_kg
        print(f"tolerance study, {name}, closed loop at m_e = {m_e} kg, against dop853 at rtol 1e-12, atol 1e-14:")
        ref = None
        for method, rtol, atol in [("dop853", 1e-12, 1e-14), *TOLERANCES]:
            p = build_problem(_with_integration(case, method, rtol, atol), text)
            r = simulate(p, m_e)  # also compiles
            best = _time(lambda p=p, m=m_e: simulate(p, m), 3)[0] if ref is not None else r.wall_time_s
            c = run_study(p, exact=False).coefficients.coefficient
            peak_tau = np.abs(r.torque_nm).max(axis=0)
            if ref is None:
                ref = (c, r, peak_tau)
                print(f"  reference: C = {c:.6f}, peak deviation {r.peak_deviation_m:.9f} m, {r.n_rhs} evaluations")
                continue
            print(f"  {method} rtol {rtol:.0e} atol {atol:.0e}: {best:.3f} s, {r.n_rhs} evaluations, "
                  f"C {(c - ref[0]) / abs(ref[0]):+.1e}, peak deviation "
                  f"{(r.peak_deviation_m - ref[1].peak_deviation_m) / ref[1].peak_deviation_m:+.1e}, peak torques "
                  f"{np.max(np.abs(peak_tau - ref[2]) / ref[2]):.1e} (relative), max |Δτ| "
                  f"{np.abs(r.torque_nm - ref[1].torque_nm).max():.1e} N·m", flush=True)
    case, text = load_case("case1")
    print("element-count study, case 1 (exact DLCC and peak deviation at 0.5 kg):")
    for ne in (1, 2, 4):
        p = build_problem(case, text, n_elements=ne)
        t = time.perf_counter()
        s = run_study(p, exact=True)
        v = verify(s.runs["initial_load"], case.dlcc.accuracy_bound_m)
        print(f"  {ne} element(s)/link: C = {s.coefficients.coefficient:.4f}, C m_e = "
              f"{s.coefficients.dlcc_as_printed_kg:.4f} kg, exact = {s.exact.payload_kg:.4f} kg, "
              f"peak deviation {v.peak_deviation_m * 1e3:.4f} mm, usage {[round(u, 4) for u in v.peak_torque_usage]}"
              f", {time.perf_counter() - t:.1f} s")


#: Models of the reduction table: (elements per link, component cut-off [Hz] or None for the full mesh).
REDUCTION_MODELS = [(1, None), (4, None), (4, 1000.0), (8, 500.0), (8, 1000.0), (8, 2000.0), (16, 1000.0)]


def reduction_table(names: tuple[str, ...] = ("case1", "case2", "case3")) -> None:
    """Peak deviation and peak torques of the closed-loop run at m_e against the full 8-element model, and the cost.

    One run per model (after a warm-up run that also compiles); the full 8-element reference costs about a
    minute per case.
    """
    import numpy as np

    print("| case | model | modes per link | peak deviation | peak torque, joint 1 / 2 | run [s] | rhs evaluations |")
    print("|---|---|---|---|---|---|---|")
    for name in names:
        case, text = load_case(name)
        m_e = case.dlcc.initial_payload_kg
        simulate(build_problem(case, text), m_e)  # compiles (first run) before anything is timed
        ref = simulate(build_problem(case, text, n_elements=8), m_e)
        ref_dev, ref_tau = ref.peak_deviation_m, np.abs(ref.torque_nm).max(axis=0)
        print(f"| {name} | 8 elements, full (reference) | – | {ref_dev * 1e3:.4f} mm | "
              f"{' / '.join(f'{t:.3f}' for t in ref_tau)} N·m | {ref.wall_time_s:.2f} | {ref.n_rhs} |")
        for ne, cutoff in REDUCTION_MODELS:
            p = build_problem(case, text, n_elements=ne, component_cutoff_hz=cutoff)
            simulate(p, m_e)
            r = simulate(p, m_e)
            tau = np.abs(r.torque_nm).max(axis=0)
            label = f"{ne} element(s), " + ("full" if cutoff is None else f"cut-off {cutoff:g} Hz")
            modes = "–" if cutoff is None else ", ".join(str(s.component_modes) for s in p.arm.links)
            print(f"| {name} | {label} | {modes} | {100 * (r.peak_deviation_m / ref_dev - 1):+.3f} % | "
                  f"{' / '.join(f'{100 * (t / t0 - 1):+.3f} %' for t, t0 in zip(tau, ref_tau))} | "
                  f"{r.wall_time_s:.2f} | {r.n_rhs} |", flush=True)


def model_costs(name: str, controller: str | None = None, payload_kg: float = 0.6) -> None:
    """One run (after a warm-up) on the full 4-element model and on the 8-element model reduced below 1000 Hz."""
    import numpy as np

    from dlcc.case import with_controller

    case, text = load_case(name)
    if controller:
        case, text = with_controller(case, text, controller)
    for ne, cutoff in ((4, None), (8, 1000.0)):
        p = build_problem(case, text, n_elements=ne, component_cutoff_hz=cutoff)
        simulate(p, payload_kg)
        r = simulate(p, payload_kg)
        print(f"{name} {case.control.type} {payload_kg:g} kg, {ne} elements"
              f"{'' if cutoff is None else f' below {cutoff:g} Hz'}: {r.wall_time_s:.2f} s, {r.n_rhs} rhs, "
              f"peak deviation {r.peak_deviation_m:.7g} m, peak torques {np.abs(r.torque_nm).max(axis=0).round(6)}")


def clamped_free_table(names: tuple[str, ...] = ("case1", "case2", "case3")) -> None:
    """The alternative the issue proposed: each link of an 8-element mesh truncated to its r lowest clamped-free
    modes (re-coordinated so that the last two are the tip displacement and slope), against the 8-element model
    reduced below 1000 Hz (itself within 0.03 % of the full one, :func:`reduction_table`)."""
    from contextlib import contextmanager

    import numpy as np
    from scipy.linalg import eigh

    import fem_model.arm as arm_module

    def clamped_free_basis(integrals, n_modes: int) -> np.ndarray:
        r = n_modes + 2
        _, phi = eigh(integrals.stiffness_matrix, integrals.mass_matrix, subset_by_index=[0, r - 1])
        to_tip = np.eye(r)
        to_tip[r - 2], to_tip[r - 1] = integrals.tip_shape @ phi, integrals.tip_slope_shape @ phi
        return phi @ np.linalg.inv(to_tip)

    @contextmanager
    def clamped_free_modes():  # build_arm's Craig-Bampton basis swapped for the clamped-free one
        original = arm_module.craig_bampton_basis
        arm_module.craig_bampton_basis = clamped_free_basis
        try:
            yield
        finally:
            arm_module.craig_bampton_basis = original

    print("| case | clamped-free modes per link | peak deviation | peak torque, joint 1 / 2 | run [s] |")
    print("|---|---|---|---|---|")
    for name in names:
        case, text = load_case(name)
        m_e = case.dlcc.initial_payload_kg
        ref = simulate(build_problem(case, text, n_elements=8, component_cutoff_hz=1000.0), m_e)
        ref_tau = np.abs(ref.torque_nm).max(axis=0)
        for r in (2, 3, 4, 5):
            base = build_problem(case, text, n_elements=8)
            specs = [dataclasses.replace(s, component_modes=r - 2) for s in base.arm.links]
            with clamped_free_modes():
                problem = dataclasses.replace(base, arm=arm_module.build_arm(specs, base_mass_kg=base.arm.base_mass_kg))
            run = simulate(problem, m_e)
            tau = np.abs(run.torque_nm).max(axis=0)
            print(f"| {name} | {r} | {100 * (run.peak_deviation_m / ref.peak_deviation_m - 1):+.1f} % | "
                  f"{' / '.join(f'{100 * (t / t0 - 1):+.1f} %' for t, t0 in zip(tau, ref_tau))} | "
                  f"{run.wall_time_s:.2f} |", flush=True)


def kernel_costs(calls: int = 100_000) -> None:
    """Nanoseconds per dynamics-kernel call, per closed-loop right-hand side, and per right-hand side of the rigid open
    loop and of ``fe_feedforward_pd`` (case 1 at m_e, in a compiled loop), and one closed-loop run (best of 3), for
    1 element, 8 reduced below 1000 Hz and 4 full."""
    import numpy as np
    from numba import njit

    from dlcc.case import with_controller
    from dlcc.control import linearized_rate, make_work, measured_rate, system_rate
    from dlcc.controllers import control_law
    from dlcc.simulation import run_law
    from fem_model.dynamics import dynamics_kernel

    @njit
    def kernel_loop(q, qd, arm, work, reps):
        for _ in range(reps):
            dynamics_kernel(q, qd, arm, arm.payload, work.mass, work.bias, work.jac, work.ee, work.frame)

    @njit
    def wrapped(q, qd, arm, work):
        dynamics_kernel(q, qd, arm, arm.payload, work.mass, work.bias, work.jac, work.ee, work.frame)

    @njit
    def wrapped_loop(q, qd, arm, work, reps):  # the same kernel behind one more compiled call taking the structures
        for _ in range(reps):
            wrapped(q, qd, arm, work)

    @njit
    def rhs_loop(t, ref, y, law, arm, work, reps, measured=False):
        total = 0.0
        dy = np.empty(y.shape[0])
        payload = arm.payload
        for _ in range(reps):  # as the integrators' stages call them
            if measured:  # the servo laws' and the rigid open loop's
                measured_rate(0, t, ref, y, law, arm, payload, work, dy)
            else:
                linearized_rate(0, t, ref, y, law, arm, payload, work, dy)
            total += dy[0]
        return total

    @njit
    def generic_rhs_loop(t, ref, y, law, arm, work, reps, mode=0):
        total = 0.0
        dy = np.empty(y.shape[0])
        for _ in range(reps):
            # the generic entry (other controllers, open loops)
            system_rate(mode, t, ref, y, law, arm, arm.payload, work, dy)
            total += dy[0]
        return total

    case, text = load_case("case1")
    m_e = case.dlcc.initial_payload_kg
    for elements, cutoff in ((1, None), (8, 1000.0), (4, None)):
        problem = build_problem(case, text, n_elements=elements, component_cutoff_hz=cutoff)
        arm = problem.arm_with_payload(m_e)
        work = make_work(arm.n_q)
        q = np.random.default_rng(0).normal(size=arm.n_q) * 0.01
        y = np.concatenate([q[2:], q[2:]])
        law, ref = control_law(problem, arm, m_e), problem.reference_rows(10)[5].copy()
        kernel_loop(q, q, arm.arrays, work, 10)
        wrapped_loop(q, q, arm.arrays, work, 10)
        rhs_loop(0.1, ref, y, law, arm.arrays, work, 10)
        generic_rhs_loop(0.1, ref, y, law, arm.arrays, work, 10)
        t_kernel, _ = _time(partial(kernel_loop, q, q, arm.arrays, work, calls), 3)
        t_wrapped, _ = _time(partial(wrapped_loop, q, q, arm.arrays, work, calls), 3)
        t_rhs, _ = _time(partial(rhs_loop, 0.1, ref, y, law, arm.arrays, work, calls), 3)
        t_generic, _ = _time(partial(generic_rhs_loop, 0.1, ref, y, law, arm.arrays, work, calls), 3)
        fe_case, fe_text = with_controller(case, text, "fe_feedforward_pd")
        fe_problem = build_problem(fe_case, fe_text, n_elements=elements, component_cutoff_hz=cutoff)
        measured = []  # measured_rate's users: direct, and through system_rate
        for label, other, mode in (("rigid open loop", run_law(problem, arm, m_e, mode=1), 1),
                                   ("fe_feedforward_pd", control_law(fe_problem, arm, m_e), 0)):
            rhs_loop(0.1, ref, y, other, arm.arrays, work, 10, True)
            generic_rhs_loop(0.1, ref, y, other, arm.arrays, work, 10, mode)
            t_direct, _ = _time(partial(rhs_loop, 0.1, ref, y, other, arm.arrays, work, calls, True), 3)
            t_through, _ = _time(partial(generic_rhs_loop, 0.1, ref, y, other, arm.arrays, work, calls, mode), 3)
            measured.append(f"{label} {t_direct / calls * 1e9:.0f} ns (through system_rate "
                            f"{t_through / calls * 1e9:.0f} ns)")
        simulate(problem, m_e)
        t_run, _ = _time(partial(simulate, problem, m_e), 3)
        label = f"{elements} element(s)" + (f", cut-off {cutoff:g} Hz" if cutoff else ", full")
        print(f"case1 {label} (n = {arm.n_q}): kernel {t_kernel / calls * 1e9:.0f} ns (behind one more call "
              f"{t_wrapped / calls * 1e9:.0f} ns), right-hand side "
              f"{t_rhs / calls * 1e9:.0f} ns (through system_rate {t_generic / calls * 1e9:.0f} ns), "
              + ", ".join(measured) + f", one run {t_run:.3f} s", flush=True)


def run_costs(controller: str | None = None) -> None:
    """One closed-loop run at m_e, best of 3, for every case at 1 element, 8 and 4 reduced below 1000 Hz and 4
    full: the markdown rows of docs/speed.md's run table (case 1 / 2 / 3)."""
    from dlcc.case import with_controller

    for elements, cutoff, label in ((1, None, "1 element"), (8, 1000.0, "8 elements, cut-off 1000 Hz"),
                                    (4, 1000.0, "4 elements, cut-off 1000 Hz"), (4, None, "4 elements, full")):
        cells = []
        for name in ("case1", "case2", "case3"):
            case, text = load_case(name)
            if controller:
                case, text = with_controller(case, text, controller)
            problem = build_problem(case, text, n_elements=elements, component_cutoff_hz=cutoff)
            m_e = case.dlcc.initial_payload_kg
            simulate(problem, m_e)  # compiled and warm
            cells.append(_time(partial(simulate, problem, m_e), 3)[0])
        print(f"| {label} | " + " / ".join(f"{c:.3f}" if c < 1 else f"{c:.2f}" for c in cells) + " s |", flush=True)


#: Relative changes of every link's Young's modulus in :func:`stiffness_sensitivity` (its frequencies change by half
#: as much).
STIFFNESS_STEPS = (-1e-3, -1e-4, 1e-4, 1e-3)


def _peaks(case, text: str, payload_kg: float, elements: int, cutoff_hz: float | None):
    """(peak deviation [m], peak |τ| per joint [N·m]) of one closed-loop run."""
    import numpy as np

    r = simulate(build_problem(case, text, n_elements=elements, component_cutoff_hz=cutoff_hz), payload_kg)
    return r.peak_deviation_m, np.abs(r.torque_nm).max(axis=0)


def _stiffer(case, eps: float):
    """The case with every link's Young's modulus scaled by 1 + eps."""
    links = [s.model_copy(update={"youngs_modulus_pa": s.youngs_modulus_pa * (1.0 + eps)}) for s in case.links]
    return case.model_copy(update={"links": links})


def stiffness_sensitivity(names: tuple[str, ...] = ("case1", "case2", "case3")) -> None:
    """Peak deviation and peak torques at m_e when every link's E is scaled by 1 + ε (all its frequencies by about
    1 + ε / 2), on the 8-element model reduced below 1000 Hz, beside what the mesh does to them (the full and the
    reduced 4-element model against the same reference): how well conditioned each peak is, and so what accuracy of
    the model's frequencies a tolerance on it asks for. Then the exact DLCC and the paper-method C of cases 1 and 2
    (the whole study, its exact search included) on the case files' model (one element per link), at E × (1 + ε)
    for ε = ±1e-3 and ±1e-2. Markdown rows of docs/speed.md."""
    print("| case | model | peak deviation | peak torque, joint 1 / 2 |")
    print("|---|---|---|---|")
    for name in names:
        case, text = load_case(name)
        m_e = case.dlcc.initial_payload_kg
        ref_dev, ref_tau = _peaks(case, text, m_e, 8, 1000.0)
        rows = [(f"E × {1.0 + eps:g}", _stiffer(case, eps), 8, 1000.0) for eps in STIFFNESS_STEPS]
        rows += [("4 elements, cut-off 1000 Hz", case, 4, 1000.0), ("4 elements, full", case, 4, None)]
        for label, c, elements, cutoff in rows:
            dev, tau = _peaks(c, text, m_e, elements, cutoff)
            print(f"| {name} | {label} | {100 * (dev / ref_dev - 1):+.3f} % | "
                  f"{' / '.join(f'{100 * (t / t0 - 1):+.3f} %' for t, t0 in zip(tau, ref_tau))} |", flush=True)
    case, text = load_case("case2")
    print("\ncase2, joint-2 peak torque at m_e by mesh: " + ", ".join(
        f"{label} {_peaks(case, text, case.dlcc.initial_payload_kg, ne, cut)[1][1]:.4f} N·m"
        for label, ne, cut in (("1 full", 1, None), ("2 full", 2, None), ("3 full", 3, None), ("4 full", 4, None),
                               ("8 below 1000 Hz", 8, 1000.0), ("16 below 1000 Hz", 16, 1000.0))), flush=True)
    print("\n| case (1 element per link) | E × | exact DLCC | paper-method C |")
    print("|---|---|---|---|")
    for name in ("case1", "case2"):  # case 3 is infeasible without load: its capacity is 0 kg at any stiffness
        case, text = load_case(name)
        base = None
        for eps in (0.0, -1e-3, 1e-3, -1e-2, 1e-2):
            study = run_study(build_problem(_stiffer(case, eps), text), exact=True)
            m = study.exact.payload_kg
            base = m if base is None else base
            print(f"| {name} | {1.0 + eps:g} | {m:.5f} kg ({100 * (m / base - 1):+.3f} %) | "
                  f"{study.coefficients.coefficient:.4f} |", flush=True)


#: Modal damping ratios of every link mode in :func:`damped_convergence` (0: the case files' undamped links).
DAMPING_RATIOS = (0.0, 0.0005, 0.001, 0.002, 0.005, 0.02)


def _damped(case, zeta: float):
    """The case with every clamped–free mode of every link damped at ratio ``zeta``."""
    return case.model_copy(update={"links": [s.model_copy(update={"damping_ratio": zeta}) for s in case.links]})


def damped_convergence(names: tuple[str, ...] = ("case1", "case2", "case3")) -> None:
    """Peak deviation and peak torques at m_e of the reduced (below 1000 Hz) and the full 4-element model against
    the full 8-element model, with every link mode damped at ratio ζ (the same ζ in all three): how much of the
    mesh's effect on the peaks is the undamped ringing of the modes the 4-element mesh gets wrong. Markdown rows of
    docs/speed.md."""
    print("| case | ζ | reduced 4 elements: peak deviation | peak torque, joint 1 / 2 "
          "| full 4 elements: peak deviation | peak torque, joint 1 / 2 |")
    print("|---|---|---|---|---|---|")
    for name in names:
        case, text = load_case(name)
        m_e = case.dlcc.initial_payload_kg
        for zeta in DAMPING_RATIOS:
            c = _damped(case, zeta)
            ref_dev, ref_tau = _peaks(c, text, m_e, 8, None)
            cells = []
            for cutoff in (1000.0, None):
                dev, tau = _peaks(c, text, m_e, 4, cutoff)
                cells += [f"{100 * (dev / ref_dev - 1):+.3f} %",
                          " / ".join(f"{100 * (t / t0 - 1):+.3f} %" for t, t0 in zip(tau, ref_tau))]
            print(f"| {name} | {zeta:g} | " + " | ".join(cells) + " |", flush=True)


def stability_table() -> None:
    """Both explicit pairs on an undamped mode (y = hω on the imaginary axis, R their stability function from the
    tableaux): where |R(iy)| first exceeds 1, and the amplitude and phase a step loses at the hω of the runs
    (docs/speed.md, what sets the step)."""
    import numpy as np

    from dlcc import dop853_tableau, dopri5_tableau

    for name, a, b in (("dop853", dop853_tableau.A, dop853_tableau.B), ("dopri5", dopri5_tableau.A, dopri5_tableau.B)):
        n = b.shape[0]
        a_full = np.zeros((n, n))
        a_full[:, :a.shape[1]] = a[:n]

        def r(y: float, a_full=a_full, b=b, n=n) -> complex:  # R(iy) = 1 + iy bᵀ (I − iy A)⁻¹ 1
            return 1.0 + 1j * y * b @ np.linalg.solve(np.eye(n) - 1j * y * a_full, np.ones(n))

        limit = next(y for y in np.arange(1, 100001) * 1e-4 if abs(r(y)) > 1.0 + 1e-12)
        losses = ", ".join(f"at hω = {y:g}: amplitude {1.0 - abs(r(y)):.1e}, phase {np.angle(r(y)) - y:+.1e} rad"
                           for y in (1.4, 2.3))
        print(f"{name}: stable on the imaginary axis up to hω = {limit:.3f}; per step {losses}", flush=True)


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--convergence", action="store_true")
    ap.add_argument("--reduction", action="store_true")
    ap.add_argument("--clamped-free", action="store_true")
    ap.add_argument("--models", metavar="CASE", default=None)
    ap.add_argument("--controller", default=None)
    ap.add_argument("--kernels", action="store_true")
    ap.add_argument("--runs", action="store_true")
    ap.add_argument("--stiffness", action="store_true")
    ap.add_argument("--stability", action="store_true")
    ap.add_argument("--damping", action="store_true")
    args = ap.parse_args()
    if args.damping:
        damped_convergence()
    elif args.stability:
        stability_table()
    elif args.stiffness:
        stiffness_sensitivity()
    elif args.kernels:
        kernel_costs()
    elif args.runs:
        run_costs(args.controller)
    elif args.models:
        model_costs(args.models, args.controller)
    elif args.clamped_free:
        clamped_free_table()
    elif args.reduction:
        reduction_table()
    elif args.convergence:
        convergence()
    else:
        timings()
