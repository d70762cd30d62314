"""Would an exponential integrator pay on this arm? A counting prototype, then the compiled one (``--compiled``).

The compiled DOP853 steps at hω ≈ 1.4 (one element per link) to 2.3 (reduced models), set by the accuracy of the
undamped ringing of the model's top modes (``benchmarks/bench.py --stability``). An exponential integrator
integrates a linear part L of the right-hand side exactly, so that ringing no longer sets its step; what it costs
instead is linear algebra: a Jacobian and an eigendecomposition whenever L is refreshed, and φ-function products
(φ_k(hL) applied to vectors) at every stage and every output time. This script measures, on the package's own
closed-loop right-hand side (``dlcc.control.system_rate``), the steps, evaluations, Jacobians and φ products an
exponential method takes against DOP853 at the same accuracy, and projects its compiled cost from unit costs
measured with numba on this machine. The integration itself runs in Python, so its wall time means nothing.
``--compiled`` times the package's compiled version of the same method instead (:mod:`dlcc.exponential`,
``[simulation] method = "exprb43"``, L refreshed every 20 ms) against DOP853, one run each, best of 5.

The method, an exponential Rosenbrock-type step of order 4 with an embedded order 3 (exprb43 of Hochbruck,
Ostermann & Schweitzer, SIAM J. Numer. Anal. 47 (2009) 786), with L frozen between refreshes:

* u' = f(t, u) = L u + N(t, u); w = J f_n + ∂f/∂t − L f_n, the remainder's first derivative along the solution,
  from one directional difference (f(t + ε, u + ε f) − f) / ε − L f, so that the remainder
  g(s) = N(t_n + s h) − N_n − s h w is O(s²) whatever L is (with L = J at every step this is exprb43 itself, of
  order 4; with L frozen the stages' errors enter through J − L and the step is of order 3);
* U₂ = u_n + ½h φ₁(½hL) f_n + ¼h² φ₂(½hL) w, D₂ = g(½); U₃ = u_n + h φ₁ f_n + h² φ₂ w + h φ₁ D₂, D₃ = g(1);
  u_{n+1} = u_n + h φ₁ f_n + h² φ₂ w + h φ₃ (16 D₂ − 2 D₃) + h φ₄ (12 D₃ − 48 D₂), all φ at hL; the error
  estimate is the φ₄ term (the order-3 solution lacks it); the step grows as 0.9 err^(−1/4) within [0.2, 5];
* output times inside a step from the same quadrature with θh for h (the cubic fit of g integrated to θh);
* the φ products through L = V Λ V⁻¹ (φ_k of each eigenvalue; L is diagonalizable here: the paper's joint gains
  give the distinct-eigenvector pairs −0.1 and −1, and cond(V) is 5e3–3e5).

Accuracy is judged as ``bench.py --convergence`` does, against DOP853 at rtol 1e-12 (atol 1e-14; DOPRI5 at rtol 1e-10
under a controller that takes DOPRI5, where DOP853 at 1e-12 hits the step limit) at m_e: the peak
deviation, the peak torques and the largest torque difference at the output samples. Not a test: run it by hand::

    python benchmarks/exponential.py                  # cases 1-3 at one element and reduced 4-element (10 min)
    python benchmarks/exponential.py --case case2 --elements 4 --cutoff 1000
    python benchmarks/exponential.py --case case2 --controller joint_pd
    python benchmarks/exponential.py --compiled       # the compiled exprb43 against DOP853, measured
    python benchmarks/exponential.py --crossover      # the same over the links' stiffness (EXPONENTIAL_FROM_HZ)
    python benchmarks/exponential.py --pd             # the PD controllers: their pair against exprb43 by mesh
    python benchmarks/exponential.py --pd --direction-step 1e-7   # ... with the increment of w before 2026-12-24
"""

from __future__ import annotations

import argparse
import math
import time
from dataclasses import dataclass

import numpy as np
from numba import njit

from dlcc.case import load_case, with_controller
from dlcc.control import make_work, system_rate
from dlcc.controllers import MODULES, module_of
from dlcc.integrator import Outputs, closed_loop_outputs
from dlcc.interpolation import reference_row
from dlcc.lapack import real_eigenvectors
from dlcc.problem import build_problem
from dlcc.simulation import integration_method, integration_tolerances, run_law, simulate

_FACTORIAL = [float(math.factorial(k)) for k in range(40)]


def phi(k: int, z: np.ndarray) -> np.ndarray:
    """φ_k(z) = Σ_j z^j / (j + k)! elementwise (complex z): Taylor below |z| = 0.5, else the recurrence."""
    out = np.empty_like(z)
    small = np.abs(z) < 0.5
    acc = np.zeros_like(z[small])
    for j in range(25, -1, -1):
        acc = acc * z[small] + 1.0 / _FACTORIAL[j + k]
    out[small] = acc
    big = z[~small]
    p = np.exp(big)
    for j in range(1, k + 1):
        p = (p - 1.0 / _FACTORIAL[j - 1]) / big
    out[~small] = p
    return out


class LinearPart:
    """A frozen linear part L (n, n) and its eigendecomposition, for products Σ_k φ_k(sL) w_k."""

    def __init__(self, jacobian: np.ndarray) -> None:
        self.matrix = jacobian
        self.eigenvalues, self.vectors = np.linalg.eig(jacobian.astype(complex))
        self.inverse = np.linalg.inv(self.vectors)

    def phi_sum(self, s: float, terms: dict[int, np.ndarray]) -> np.ndarray:
        """Σ_k φ_k(s L) terms[k], real (n,)."""
        z = s * self.eigenvalues
        acc = np.zeros(len(z), complex)
        for k, w in terms.items():
            acc += phi(k, z) * (self.inverse @ w)
        return (self.vectors @ acc).real


@dataclass
class Counts:
    """What a run of the prototype spent."""

    steps: int = 0
    rejected: int = 0
    evaluations: int = 0
    jacobians: int = 0
    transforms: int = 0  # complex (n, n) products with V or V⁻¹, each with its n φ values


def _runge_kutta(case) -> str:
    """The Runge–Kutta pair the exponential method is measured against: the controller's under ``"auto"``, DOP853
    where that is the exponential method itself (the paper's law since it became its default)."""
    method = integration_method(case)
    return "dop853" if method == "exprb43" else method


class ClosedLoop:
    """The package's closed loop at m_e on one model, as f(segment, t, y) with a counter."""

    def __init__(self, name: str, elements: int | None, cutoff_hz: float | None, rtol: float | None = None,
                 atol: float | None = None, controller: str | None = None, method: str | None = None) -> None:
        case, text = load_case(name)
        if controller:
            case, text = with_controller(case, text, controller)
        given = {"method": method, "rtol": rtol, "atol": atol}
        case = case.model_copy(update={"simulation": case.simulation.model_copy(
            update={k: v for k, v in given.items() if v is not None})})
        self.problem = build_problem(case, text, n_elements=elements, component_cutoff_hz=cutoff_hz)
        self.payload_kg = case.dlcc.initial_payload_kg
        self.plant = self.problem.arm_with_payload(self.payload_kg)
        self.law = run_law(self.problem, self.plant, self.payload_kg, 0)
        arrays = self.plant.arrays
        n_j = arrays.theta_index.shape[0]
        self.n_state = 2 * (self.plant.n_q - 2)
        self.work = make_work(2 + n_j + arrays.flexural_index.shape[0])
        self.interp, self.t_ref = np.empty((3, 2 + n_j)), np.empty(6 + 3 * n_j)
        self.counts = Counts()

    def rate(self, segment, t: float, y: np.ndarray) -> np.ndarray:
        self.counts.evaluations += 1
        reference_row(t, segment, self.interp, self.t_ref)
        dy = np.empty(self.n_state)
        system_rate(0, t, self.t_ref, y, self.law, self.plant.arrays, self.plant.arrays.payload, self.work, dy)
        return dy

    def jacobian(self, segment, t: float, y: np.ndarray, rate: np.ndarray) -> np.ndarray:
        """Forward-difference Jacobian (n evaluations)."""
        self.counts.jacobians += 1
        out = np.empty((self.n_state, self.n_state))
        for k in range(self.n_state):
            d = 1e-7 * max(1e-2, abs(y[k]))
            yp = y.copy()
            yp[k] += d
            out[:, k] = (self.rate(segment, t, yp) - rate) / d
        return out

    def initial_state(self) -> np.ndarray:
        y = np.zeros(self.n_state)
        th = self.plant.theta_index - 2
        y[th] = self.problem.joint_ref[0, 0]
        y[self.plant.n_q - 2 + th] = self.problem.joint_ref[0, 1]
        return y

    def outputs(self, states: np.ndarray) -> Outputs:
        k, n, n_j = len(states), self.plant.n_q, self.plant.n_links
        out = Outputs(np.empty((k, n)), np.empty((k, n)), np.empty((k, n)), np.empty((k, n_j)), np.empty((k, 2)),
                      np.empty((k, 2)))
        closed_loop_outputs(0, self.problem.t_s, states, self.problem.reference_rows(k), self.law,
                            self.plant.arrays, self.plant.base_mass_kg, out)
        return out


def exponential_run(loop: ClosedLoop, rtol: float, refresh_s: float, window_control: bool = True) -> np.ndarray:
    """States at the output samples (k, n) by the frozen-L exprb43 step; L = J refreshed every ``refresh_s``
    (0: at every step, which is exprb43 itself). atol = rtol / 100, as the package's defaults. With
    ``window_control`` the step grows by the largest error norm of the last three accepted steps and not right
    after a rejection (DOP853's rule in :func:`dlcc.integrator.dop853`), else by the last step's alone."""
    atol, t_grid = rtol / 100.0, loop.problem.t_s
    states = np.zeros((len(t_grid), loop.n_state))
    states[0] = y = loop.initial_state()
    h, lin, t_lin, c = 1e-4, None, -np.inf, loop.counts
    recent, rejected = (0.0, 0.0), False  # the two accepted error norms before, whether the last step failed
    for seg in loop.problem.segments:
        t, t_end = seg.t_start_s, seg.t_end_s
        sel = np.nonzero((t_grid > t) & (t_grid <= t_end))[0]
        i_out, fn = 0, loop.rate(seg, t, y)
        while t < t_end - 1e-15:
            if lin is None or t - t_lin >= refresh_s:
                lin, t_lin = LinearPart(loop.jacobian(seg, t, y, fn)), t
            big_l = lin.matrix
            eps = min(1e-7, t_end - t)
            w = (loop.rate(seg, t + eps, y + eps * fn) - fn) / eps - big_l @ fn
            c.transforms += 2  # f_n and w into the eigenbasis, once per step
            while True:
                h = min(h, t_end - t)
                u2 = y + lin.phi_sum(h / 2, {1: h / 2 * fn, 2: (h / 2) ** 2 * w})
                d2 = loop.rate(seg, t + h / 2, u2) - fn - big_l @ (u2 - y) - w * h / 2
                u3 = y + lin.phi_sum(h, {1: h * (fn + d2), 2: h * h * w})
                d3 = loop.rate(seg, t + h, u3) - fn - big_l @ (u3 - y) - w * h
                a3, a4 = h * (16 * d2 - 2 * d3), h * (12 * d3 - 48 * d2)
                error = lin.phi_sum(h, {4: a4})
                y_new = y + lin.phi_sum(h, {1: h * fn, 2: h * h * w, 3: a3, 4: a4})
                c.transforms += 7  # d2, d3 in; u2, u3, the error, y_new out; ~1 for the three real L products
                scale = atol + rtol * np.maximum(np.abs(y), np.abs(y_new))
                err = float(np.sqrt(np.mean((error / scale) ** 2))) if np.all(np.isfinite(y_new)) else np.inf
                if err <= 1.0:
                    break
                c.rejected += 1
                rejected = True
                h *= max(0.2, 0.9 * err ** -0.25) if np.isfinite(err) else 0.2
            while i_out < len(sel) and t_grid[sel[i_out]] <= t + h + 1e-15:
                th = (t_grid[sel[i_out]] - t) / h
                states[sel[i_out]] = y_new if abs(th - 1.0) < 1e-12 else y + lin.phi_sum(
                    th * h, {1: th * h * fn, 2: (th * h) ** 2 * w, 3: th ** 3 * a3, 4: th ** 4 * a4})
                c.transforms += 1  # out of the eigenbasis: its inputs are the step's
                i_out += 1
            t, y = t + h, y_new
            c.steps += 1
            if t < t_end - 1e-15:
                fn = loop.rate(seg, t, y)
            window = max(err, *recent) if window_control else err
            factor = min(5.0, max(0.2, 0.9 * max(window, 1e-10) ** -0.25))
            h *= min(factor, 1.0) if rejected else factor
            recent, rejected = (recent[1], err), False
    return states


@njit(cache=False)
def _eig_loop(a, reps):
    """The kernel's refresh decomposition: LAPACK's real dgeev and the real inverse of its basis (the half basis
    built from them costs O(n²) more)."""
    s = 0.0
    for _ in range(reps):
        wr, _, basis = real_eigenvectors(a)
        s += wr[0] + np.linalg.inv(basis)[0, 0]
    return s


@njit(cache=False)
def _transform_loop(v, lam, w, reps):
    """One transform as compiled code would do it: n complex exponentials (the φ values) and a complex
    matrix-vector product."""
    out = 0.0
    wc = w.astype(np.complex128)
    for r in range(reps):
        out += (v @ (np.exp(lam * (1.0 + 1e-9 * r)) * wc))[0].real
    return out


def unit_costs_s(n: int, reps: int = 2000) -> tuple[float, float]:
    """Compiled cost [s] of a refresh's eigendecomposition with its inverse (the kernel's real one), and of one
    transform, at size n."""
    rng = np.random.default_rng(0)
    a = rng.standard_normal((n, n))
    lam, v = np.linalg.eig(a.astype(complex))
    w = rng.standard_normal(n)
    _eig_loop(a, 1)
    _transform_loop(v, lam, w, 1)
    t0 = time.perf_counter()
    _eig_loop(a, reps)
    t1 = time.perf_counter()
    _transform_loop(v, lam, w, reps * 10)
    t2 = time.perf_counter()
    return (t1 - t0) / reps, (t2 - t1) / (reps * 10)


def _errors(loop: ClosedLoop, tau: np.ndarray, tip: np.ndarray, ref) -> str:
    dev = np.linalg.norm(tip - loop.problem.desired_tip_m, axis=1).max()
    peaks, ref_peaks = np.abs(tau).max(axis=0), np.abs(ref.torque_nm).max(axis=0)
    return (f"{(dev - ref.peak_deviation_m) / ref.peak_deviation_m:+.1e} | "
            f"{np.max(np.abs(peaks - ref_peaks) / ref_peaks):.1e} | {np.abs(tau - ref.torque_nm).max():.1e}")


def model_rows(name: str, elements: int | None, cutoff_hz: float | None,
               variants: tuple[tuple[float, float], ...], controller: str | None = None) -> None:
    """Print the table rows of one model: the package's integrator at its defaults, then each (rtol, refresh)
    variant of the prototype."""
    base_name = name
    model = f"{elements or 1} el." + (f", cut-off {cutoff_hz:g} Hz" if cutoff_hz else "")
    method = _runge_kutta(ClosedLoop(name, elements, cutoff_hz, controller=controller).problem.case)
    base = ClosedLoop(name, elements, cutoff_hz, controller=controller, method=method)
    ref_rtol = 1e-12 if method == "dop853" else 1e-10  # DOP853 at 1e-12 under joint_pd: rounding noise, step limit
    ref_loop = ClosedLoop(name, elements, cutoff_hz, ref_rtol, ref_rtol / 100, controller, method)
    ref = simulate(ref_loop.problem, ref_loop.payload_kg)
    simulate(base.problem, base.payload_kg)
    best = min(simulate(base.problem, base.payload_kg).wall_time_s for _ in range(5))
    run = simulate(base.problem, base.payload_kg)
    per_eval_s = best / run.n_rhs
    eig_s, transform_s = unit_costs_s(base.n_state)
    name = f"{name}, {base.problem.case.control.type}"
    rtol = integration_tolerances(base.problem.case, method)[0]
    default = f"{method.upper()}, rtol {rtol:.0e} (its default; reference rtol {ref_rtol:.0e})"
    print(f"| {name} | {model} | {default} | – | {run.n_rhs:,} | – | – | "
          f"{_errors(base, run.torque_nm, run.tip_m, ref)} | {best * 1e3:.0f} (measured) |", flush=True)
    for rtol, refresh_s in variants:
        loop = ClosedLoop(base_name, elements, cutoff_hz, controller=controller)
        out = loop.outputs(exponential_run(loop, rtol, refresh_s))
        c = loop.counts
        projected = c.evaluations * per_eval_s + c.jacobians * eig_s + c.transforms * transform_s
        how = "every step" if refresh_s == 0 else f"every {refresh_s * 1e3:g} ms"
        print(f"| {name} | {model} | exprb43, L refreshed {how}, rtol {rtol:.0e} | {c.steps:,} (+{c.rejected:,}) | "
              f"{c.evaluations:,} | {c.jacobians:,} | {c.transforms:,} | {_errors(loop, out.tau, out.tip, ref)} | "
              f"{projected * 1e3:.0f} (projected) |", flush=True)
    print(f"  unit costs at n = {base.n_state}: one evaluation {per_eval_s * 1e6:.2f} µs (DOP853's run / its "
          f"evaluations), eigendecomposition + inverse {eig_s * 1e6:.0f} µs, transform {transform_s * 1e6:.2f} µs",
          flush=True)


VARIANTS = ((1e-5, 0.0), (1e-5, 0.02), (1e-5, 0.1))

#: (method, rtol) of the compiled table: DOP853 at its default (under joint_pd: DOPRI5, its method), the compiled
#: exprb43 at 1e-5 and at 1e-6.
COMPILED = (("dop853", 1e-6), ("exprb43", 1e-5), ("exprb43", 1e-6))


def compiled_rows(name: str, elements: int | None, cutoff_hz: float | None, controller: str | None = None) -> None:
    """Rows of the compiled table: one run of :func:`dlcc.simulation.simulate` per method (best of 5, warm),
    against the reference of :func:`model_rows`; the controller's Runge–Kutta pair first (:func:`_runge_kutta`)."""
    model = f"{elements or 1} el." + (f", cut-off {cutoff_hz:g} Hz" if cutoff_hz else "")
    auto = _runge_kutta(ClosedLoop(name, elements, cutoff_hz, controller=controller).problem.case)
    ref_rtol = 1e-12 if auto == "dop853" else 1e-10
    ref_loop = ClosedLoop(name, elements, cutoff_hz, ref_rtol, ref_rtol / 100, controller, auto)
    ref = simulate(ref_loop.problem, ref_loop.payload_kg)
    for method, rtol in ((auto, 1e-6), *COMPILED[1:]):
        loop = ClosedLoop(name, elements, cutoff_hz, rtol, rtol / 100, controller, method)
        run = simulate(loop.problem, loop.payload_kg)
        best = min(simulate(loop.problem, loop.payload_kg).wall_time_s for _ in range(5))
        print(f"| {name} | {model} | {method}, rtol {rtol:.0e} | {run.n_rhs:,} | "
              f"{_errors(loop, run.torque_nm, run.tip_m, ref)} | {best * 1e3:.1f} |", flush=True)


#: Second moments of area [m⁴] of the crossover table: the cases' own 5.5e-8 down to 5.5e-10.
CROSSOVER_I_M4 = (5.5e-8, 3e-8, 2e-8, 1e-8, 5.5e-9, 5.5e-10)


def crossover_rows(names: tuple[str, ...] = ("case1", "case2", "case3")) -> None:
    """Where exprb43 stops paying (``dlcc.simulation.EXPONENTIAL_FROM_HZ``): one run at m_e of each case with every
    link's I replaced, exprb43 at rtol 1e-5 against DOP853 at 1e-6 (best of 3, warm), against the model's fastest
    clamped–free link mode."""
    from dlcc.case import parse_case
    from dlcc.simulation import fastest_link_mode_hz

    print("| case | I [m⁴] | fastest link mode [Hz] | DOP853 [ms] (evaluations) | exprb43 [ms] (evaluations) | "
          "exprb43 / DOP853 |")
    print("|---|---|---|---|---|---|")
    for name in names:
        case, text = load_case(name)
        for second_moment in CROSSOVER_I_M4:
            data = case.model_dump(mode="json", exclude_none=True)
            for link in data["links"]:
                link["area_moment_m4"] = second_moment
            timed = {}
            for method in ("dop853", "exprb43"):
                data["simulation"] = {**data.get("simulation", {}), "method": method}
                problem = build_problem(parse_case(data, "crossover"), text)
                m = problem.case.dlcc.initial_payload_kg
                run = simulate(problem, m)
                timed[method] = (min(simulate(problem, m).wall_time_s for _ in range(3)), run.n_rhs)
            (t_rk, n_rk), (t_exp, n_exp) = timed["dop853"], timed["exprb43"]
            print(f"| {name} | {second_moment:.2g} | {fastest_link_mode_hz(problem.arm):.0f} | {t_rk * 1e3:.1f} "
                  f"({n_rk:,}) | {t_exp * 1e3:.1f} ({n_exp:,}) | {t_exp / t_rk:.2f} |", flush=True)


PD_MODELS = ((1, float("inf")), (4, 1000.0), (8, 1000.0))
#: Payloads of the PD rows [kg]: None is the case's m_e; 16 kg is near case 2's capacity under the joint PD.
PD_PAYLOADS_KG = (None, 16.0)


def pd_rows(names: tuple[str, ...] = ("case1", "case2", "case3")) -> None:
    """The PD controllers' loops, their Runge-Kutta pair against exprb43 (the joint PD's method under "auto" since
    2026-12-24, with its directional-difference increment of 1e-4 s; the feed-forward's loop too since, at 1e-7 s): one
    run at each of :data:`PD_PAYLOADS_KG` under ``joint_pd`` on one unreduced element per link and on the reduced
    4- and 8-element models, its pair (DOPRI5) against exprb43, both at their default tolerances (best of 2, warm),
    and the finite-element feed-forward's loop on the reduced plants (its controller's model the case's); exprb43's
    peaks against the pair's (whose tighter steps make it the more accurate)."""
    from dlcc.simulation import fastest_link_mode_hz

    print("| controller | case | model (plant) | payload [kg] | fastest mode [Hz] | pair [s] (evaluations) | "
          "exprb43 [s] (evaluations) | exprb43 / pair | peak deviation, peak torques, max abs(Δτ) [N·m] against "
          "the pair |")
    print("|---|---|---|---|---|---|---|---|---|")
    for controller in ("joint_pd", "fe_feedforward_pd"):
        for name in names:
            case, text = with_controller(*load_case(name), controller)
            for (elements, cutoff), payload in ((model, p) for model in PD_MODELS for p in PD_PAYLOADS_KG):
                m = case.dlcc.initial_payload_kg if payload is None else payload
                if controller == "fe_feedforward_pd" and elements == 1:
                    continue  # on its own model the loop is the paper's closed loop, integrated as that is
                runs = {}
                for method in ("pair", "exprb43"):
                    named = case.model_copy(update={"simulation": case.simulation.model_copy(
                        update={"method": module_of(controller).RUNGE_KUTTA if method == "pair" else
                                method})})
                    plant = build_problem(named, text, n_elements=elements, component_cutoff_hz=cutoff)
                    own = build_problem(named, text) if controller == "fe_feedforward_pd" else plant
                    arm = plant.arm_with_payload(m)
                    run = simulate(own, m, arm=arm)
                    runs[method] = (min(run.wall_time_s, simulate(own, m, arm=arm).wall_time_s), run)
                (t_rk, rk), (t_exp, exp) = runs["pair"], runs["exprb43"]
                dev = exp.deviation_norm_m.max() / rk.deviation_norm_m.max() - 1.0
                tau = np.abs(np.abs(exp.torque_nm).max(0) / np.abs(rk.torque_nm).max(0) - 1.0).max()
                model = f"{elements} el." + (f" < {cutoff:g} Hz" if np.isfinite(cutoff) else ", full")
                print(f"| {controller} | {name} | {model} | {m:g} | {fastest_link_mode_hz(plant.arm):.0f} | {t_rk:.3f} "
                      f"({rk.n_rhs:,}) | {t_exp:.3f} ({exp.n_rhs:,}) | {t_exp / t_rk:.2f} | {dev:+.1e}, {tau:.1e}, "
                      f"{np.abs(exp.torque_nm - rk.torque_nm).max():.1e} |", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", action="append", help="case name (repeatable); default: the table's models")
    ap.add_argument("--elements", type=int)
    ap.add_argument("--cutoff", type=float)
    ap.add_argument("--controller", help="the controller instead of the case's (for example joint_pd)")
    ap.add_argument("--compiled", action="store_true",
                    help="time the package's compiled exprb43 (method = \"exprb43\") against DOP853 instead")
    ap.add_argument("--crossover", action="store_true",
                    help="exprb43 against DOP853 over the links' second moment of area (EXPONENTIAL_FROM_HZ)")
    ap.add_argument("--pd", action="store_true",
                    help="the PD controllers' Runge-Kutta pairs against exprb43 by mesh and payload")
    ap.add_argument("--direction-step", type=float, metavar="S",
                    help="exprb43's directional-difference increment for w [s] under every controller, for this "
                         "measurement (default: each controller's DIRECTION_STEP_S; the joint PD's was 1e-7 s "
                         "until 2026-12-24)")
    args = ap.parse_args()
    if args.direction_step is not None:
        for module in MODULES:  # read at each run by dlcc.integration_choice.direction_step_s
            module.DIRECTION_STEP_S = args.direction_step
    if args.pd:
        pd_rows(tuple(args.case) if args.case else ("case1", "case2", "case3"))
        return
    if args.crossover:
        crossover_rows(tuple(args.case) if args.case else ("case1", "case2", "case3"))
        return
    models = ([(c, args.elements, args.cutoff) for c in args.case] if args.case else
              [("case1", None, None), ("case2", None, None), ("case3", None, None), ("case1", 4, 1000.0),
               ("case2", 4, 1000.0), ("case3", 4, 1000.0)])
    if args.compiled:
        print("| case | model | integrator | evaluations | peak deviation | peak torques | max abs(Δτ) [N·m] | "
              "one run [ms] |")
        print("|---|---|---|---|---|---|---|---|")
        for name, elements, cutoff in models:
            compiled_rows(name, elements, cutoff, args.controller)
        return
    print("| case | model | integrator | steps (rejected) | evaluations | Jacobians | transforms | peak deviation | "
          "peak torques | max abs(Δτ) [N·m] | one run [ms] |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for name, elements, cutoff in models:
        model_rows(name, elements, cutoff, VARIANTS, args.controller)


if __name__ == "__main__":
    main()
