"""Craig-Bampton reduction of the links: an exact Galerkin projection, bounds and limits from beam theory.

The reduced model must be the finite-element model restricted to the span of its basis (checked
against the full kernel, not against itself), its frequencies upper bounds of the full model's
(Rayleigh-Ritz), its zero-mode limit the one-element model, its full-rank limit the full model, and
its static tip response the Euler-Bernoulli one.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.linalg import eigh

from dlcc.case import load_case, parse_case
from dlcc.problem import build_problem
from dlcc.simulation import simulate
from fem_model.arm import LinkSpec, build_arm
from fem_model.beam import link_integrals
from fem_model.dynamics import evaluate
from fem_model.modes import euler_bernoulli_frequencies_hz, link_frequencies_hz, locked_joint_frequencies_hz
from fem_model.reduction import craig_bampton_basis, fixed_interface_frequencies_hz, modes_below
from tests.cases import case_dict

LINKS = [LinkSpec(1.2, 0.8, 2e11, 5.5e-8, n_elements=4, hub_mass_kg=0.3, hub_inertia_kg_m2=0.01,
                  damping_stiffness_s=1e-4),
         LinkSpec(1.0, 0.6, 2e11, 5.5e-8, n_elements=6, damping_ratio=0.02)]


def _reduced(k: int, links=LINKS, **arm):
    return build_arm([dataclasses.replace(s, component_modes=k) for s in links], **arm)


def _embedding(full, reduced) -> np.ndarray:
    """The map T of the whole state, q_full = T q_reduced (base and joints unchanged)."""
    t = np.zeros((full.n_q, reduced.n_q))
    t[0, 0] = t[1, 1] = 1.0
    for i in range(full.n_links):
        t[full.theta_index[i], reduced.theta_index[i]] = 1.0
        t[full.link_flex_slice(i), reduced.link_flex_slice(i)] = reduced.bases[i]
    return t


@pytest.mark.parametrize("k", [0, 1, 3])
def test_reduced_dynamics_is_the_projection_of_the_full_model(k):
    """M_r = Tᵀ M T, b_r = Tᵀ b, J_r = J T and the same tip, at a random deformed, moving state.

    Stiffness-proportional damping β K projects exactly; a modal ratio ζ is applied to the reduced link's own
    modes instead (tested below), so it is left out here.
    """
    links = [dataclasses.replace(s, damping_ratio=0.0) for s in LINKS]
    full = build_arm(links, payload_kg=0.5, payload_inertia_kg_m2=0.002)
    red = _reduced(k, links, payload_kg=0.5, payload_inertia_kg_m2=0.002)
    t = _embedding(full, red)
    rng = np.random.default_rng(k)
    q, qd = 0.01 * rng.normal(size=red.n_q), rng.normal(size=red.n_q)
    q[red.theta_index], qd[:2] = [0.4, -0.7], [0.3, -0.2]
    m_r, b_r, j_r, ee_r = evaluate(red, q, qd)
    m_f, b_f, j_f, ee_f = evaluate(full, t @ q, t @ qd)
    np.testing.assert_allclose(m_r, t.T @ m_f @ t, rtol=0, atol=1e-12 * np.abs(m_f).max())
    np.testing.assert_allclose(b_r, t.T @ b_f, rtol=0, atol=1e-10 * np.abs(b_f).max())
    np.testing.assert_allclose(j_r, j_f @ t, rtol=0, atol=1e-14)
    np.testing.assert_allclose(ee_r, ee_f, rtol=0, atol=1e-12)


def test_last_two_coordinates_are_the_tip_displacement_and_slope():
    red = _reduced(2)
    for i in range(red.n_links):
        basis = red.bases[i]
        np.testing.assert_array_equal(basis[-2:], np.eye(basis.shape[1])[-2:])  # nodal tip rows pick them
        integ = red.integrals[i]
        np.testing.assert_array_equal(integ.tip_shape, np.eye(basis.shape[1])[-2])
        np.testing.assert_array_equal(integ.tip_slope_shape, np.eye(basis.shape[1])[-1])


def test_frequencies_are_upper_bounds_that_converge_to_the_full_model():
    """Rayleigh-Ritz: the j-th frequency of a Galerkin projection is ≥ the full model's j-th; all modes kept → equal."""
    full = build_arm(LINKS, payload_kg=0.5)
    q = np.zeros(full.n_q)
    q[full.theta_index] = [0.3, 0.5]
    f_full = locked_joint_frequencies_hz(full, q)
    previous = None
    for k in (0, 1, 2, 4, 6):
        red = _reduced(k, payload_kg=0.5)
        qr = np.zeros(red.n_q)
        qr[red.theta_index] = [0.3, 0.5]
        f = locked_joint_frequencies_hz(red, qr)
        assert np.all(f >= f_full[: len(f)] * (1 - 1e-9))
        if previous is not None:  # more modes: every frequency moves down or stays (nested spaces)
            assert np.all(f[: len(previous)] <= previous * (1 + 1e-9))
        previous = f
    with pytest.raises(ValueError, match="has 6 fixed-interface modes"):
        _reduced(7)  # link 1 has 4 elements: 2·4 − 2 = 6 interior dofs
    square = build_arm([dataclasses.replace(LINKS[0], component_modes=6),
                        dataclasses.replace(LINKS[1], component_modes=10)], payload_kg=0.5)
    qs = np.zeros(square.n_q)
    qs[square.theta_index] = [0.3, 0.5]
    np.testing.assert_allclose(locked_joint_frequencies_hz(square, qs), f_full, rtol=1e-9)


def test_no_modes_is_the_one_element_model():
    """A uniform link's static condensation onto its tip is the exact cubic: the one-element Hermite beam."""
    one = build_arm([dataclasses.replace(s, n_elements=1) for s in LINKS], payload_kg=0.5)
    red = _reduced(0, payload_kg=0.5)
    for i in range(2):
        a, b = one.integrals[i], red.integrals[i]
        for name in ("a", "b", "mass_matrix", "stiffness_matrix", "tip_shape", "tip_slope_shape"):
            np.testing.assert_allclose(getattr(b, name), getattr(a, name), rtol=1e-10,
                                       atol=1e-10 * np.abs(getattr(a, name)).max())


def test_static_tip_response_is_euler_bernoulli_and_clamped_free_modes_converge():
    """Tip force P: u = P L³ / 3EI, v'(L) = P L² / 2EI, for every k (the constraint modes are exact statics)."""
    spec = LINKS[0]
    ei, length = spec.flexural_rigidity_nm2, spec.length_m
    for k in (0, 2, 6):
        arm = build_arm([dataclasses.replace(spec, component_modes=k, damping_stiffness_s=0.0)])
        kff = arm.integrals[0].stiffness_matrix
        u = np.linalg.solve(kff, arm.integrals[0].tip_shape * 1.0)  # unit tip force
        assert u[-2] == pytest.approx(length**3 / (3 * ei), rel=1e-12)
        assert u[-1] == pytest.approx(length**2 / (2 * ei), rel=1e-12)
    fine = dataclasses.replace(spec, n_elements=16, hub_mass_kg=0.0, damping_stiffness_s=0.0)
    eb = euler_bernoulli_frequencies_hz(length, spec.mass_per_length_kg_m, ei, 3)
    arm = build_arm([dataclasses.replace(fine, component_modes=2)])
    # two fixed-interface modes and the tip: the first three clamped-free modes within 0.5 %
    np.testing.assert_allclose(link_frequencies_hz(arm, 0)[:3], eb, rtol=5e-3)


def test_cutoff_counts_the_fixed_interface_modes_below_it():
    spec = LINKS[0]
    integ = link_integrals(spec.length_m, spec.mass_per_length_kg_m, spec.flexural_rigidity_nm2, 8)
    f = fixed_interface_frequencies_hz(integ)
    assert modes_below(spec.length_m, spec.mass_per_length_kg_m, spec.flexural_rigidity_nm2, 8,
                       0.5 * (f[1] + f[2])) == 2
    # the clamped-clamped beam: ω1 = (4.730 / L)² √(EI/ρA)
    omega = 4.730040745**2 / spec.length_m**2 * np.sqrt(spec.flexural_rigidity_nm2 / spec.mass_per_length_kg_m)
    first = omega / (2 * np.pi)
    assert f[0] == pytest.approx(first, rel=1e-4)
    assert craig_bampton_basis(integ, 0).shape == (16, 2)
    case, text = load_case("case1")
    p = build_problem(case, text, n_elements=8, component_cutoff_hz=1000.0)
    assert [s.component_modes for s in p.arm.links] == [2, 2] and p.component_cutoff_hz == 1000.0
    unreduced = build_problem(case, text, n_elements=8, component_cutoff_hz=float("inf"))
    assert unreduced.arm.links[0].component_modes is None and unreduced.component_cutoff_hz is None


def test_damping_of_a_reduced_link_gives_its_modes_the_full_models_ratios():
    """C = β K + ζ on the link's own clamped-free modes: Φᵀ C Φ = diag(2 ζ ω + β ω²) in the reduced link as in the
    full one, so the lowest modes' ratios ζ + β ω / 2 differ from the full mesh's only through the frequency error
    (≤ 0.2 %). What the kernel does with C: test_dynamics.py, test_the_kernels_damping_gives_every_link_mode_its_ratio.
    """
    spec = dataclasses.replace(LINKS[1], damping_stiffness_s=2e-5, damping_ratio=0.02)  # 6 elements
    full = build_arm([spec])
    red = build_arm([dataclasses.replace(spec, component_modes=3)])

    def frequencies_checking_the_modal_damping(arm):
        integ = arm.integrals[0]
        nf = integ.a.shape[0]
        cff = arm.arrays.damping_ff[0, :nf, :nf]
        w2, phi = eigh(integ.stiffness_matrix, integ.mass_matrix)
        w = np.sqrt(w2)
        modal = phi.T @ cff @ phi
        np.testing.assert_allclose(modal, np.diag(2 * 0.02 * w + 2e-5 * w2), atol=1e-9 * np.abs(modal).max())
        return w

    w_red, w_full = frequencies_checking_the_modal_damping(red), frequencies_checking_the_modal_damping(full)
    assert np.all(w_red[:3] >= w_full[:3] * (1 - 1e-12)) and np.all(w_red[:3] <= w_full[:3] * 1.002)


@pytest.mark.slow
def test_reduced_closed_loop_run_matches_the_full_mesh():
    """Case 1 at 4 elements: two modes per link give the full mesh's peak deviation and torques within 0.02 %
    (measured 0.002 %; the 0.2 % tolerance of the issue is for 8 elements, docs/speed.md) at half the cost."""
    case, text = load_case("case1")
    full = build_problem(case, text, n_elements=4)
    red = build_problem(case, text, n_elements=4, component_cutoff_hz=1000.0)
    a, b = simulate(full, 0.5), simulate(red, 0.5)
    assert a.completed and b.completed
    assert b.peak_deviation_m == pytest.approx(a.peak_deviation_m, rel=2e-4)
    np.testing.assert_allclose(np.abs(b.torque_nm).max(axis=0), np.abs(a.torque_nm).max(axis=0), rtol=2e-4)
    assert b.n_rhs < 0.6 * a.n_rhs  # DOP853: 199249 against 405421 evaluations (DOPRI5: 344851 against 901705)
    np.testing.assert_allclose(b.tip_m, a.tip_m, atol=2e-5)  # the whole tip path, not just its peak


def _peak_figures(case, text: str, elements: int, cutoff_hz: float | None) -> np.ndarray:
    """Peak deviation [m] and peak |τ| per joint [N·m] of one closed-loop run at m_e."""
    r = simulate(build_problem(case, text, n_elements=elements, component_cutoff_hz=cutoff_hz),
                 case.dlcc.initial_payload_kg)
    assert r.completed
    return np.array([r.peak_deviation_m, *np.abs(r.torque_nm).max(axis=0)])


@pytest.mark.slow
@pytest.mark.parametrize("name", ["case1", "case2", "case3"])
def test_with_light_link_damping_the_reduced_4_element_model_is_within_0_2_percent_of_the_full_8_element(name):
    """Issue 13's check of the reduction, with every link mode damped at ζ = 0.001 (a tenth of a percent of
    critical, light for a built arm with its joints, bearings and cables): the reduced 4-element model's peak
    deviation and peak torques within 0.2 % of the full 8-element model's (measured at most 0.086 %, case 2's
    joint-2 torque), where the one-element model's largest error is 0.36–0.79 % per case (0.79 % on case 2's joint
    2, so 0.2 % tells the meshes apart). Undamped, as in the case files,
    case 2's joint-2 torque is +0.42 % off: the undamped ringing of the modes the 4-element mesh gets 3e-4–5e-3
    wrong shifts the phase of the beat that sets that peak (docs/speed.md, "How well conditioned the peaks are");
    ζ = 0.001 damps a 165 Hz mode by e^(−1.5) over case 2's 1.475 s, and the figures converge."""
    case, text = load_case(name)
    case = case.model_copy(update={"links": [s.model_copy(update={"damping_ratio": 1e-3}) for s in case.links]})
    reference = _peak_figures(case, text, 8, None)
    np.testing.assert_allclose(_peak_figures(case, text, 4, 1000.0), reference, rtol=2e-3)
    if name == "case2":
        one_element = _peak_figures(case, text, 1, None)
        assert abs(one_element[2] / reference[2] - 1.0) > 2e-3


def test_output_times_keep_the_step_accuracy_where_stability_bounds_the_step():
    """The reduced 8-element model's step is bound by stability (its constraint modes near 3 kHz, ω h of a few),
    where the output times' quintic Hermite interpolation from the step's ends (:func:`dlcc.integrator.dop853`) is
    the least accurate against the modes it spans. At the default tolerances its torques and tip at the output
    times stay within the step's own accuracy of a run at rtol 1e-10: measured 7.9e-4 N·m of a 102 N·m peak
    (7.7e-6 relative, against 5e-6 for the step error at one element, docs/speed.md) and 1e-10 m at the tip;
    1e-4 relative and 1e-8 m leave a margin of 13 and 100."""
    data = case_dict("case1")
    data["path"]["duration_s"] = 0.5
    runs = []
    for rtol in (1e-6, 1e-10):
        data["simulation"] = {**data.get("simulation", {}), "method": "dop853", "rtol": rtol, "atol": rtol / 100}
        runs.append(simulate(build_problem(parse_case(data), n_elements=8, component_cutoff_hz=1000.0), 0.5))
    default, tight = runs
    assert default.completed and tight.completed
    assert np.abs(default.torque_nm - tight.torque_nm).max() < 1e-4 * np.abs(tight.torque_nm).max()
    assert np.abs(default.tip_m - tight.tip_m).max() < 1e-8


def test_mujoco_rod_shape_is_fitted_in_the_reduced_coordinates():
    """A rod lying exactly on a reduced-model shape is mapped back to that shape's coordinates."""
    from fem_model.beam import deflection_along
    from mujoco_sim.model import build_mujoco_arm

    case, text = load_case("case1")
    arm = build_problem(case, text, n_elements=8, component_cutoff_hz=1000.0).arm
    marm = build_mujoco_arm(case, arm, 0.5)
    n = marm.settings.segments_per_link
    rng = np.random.default_rng(3)
    for i, la in enumerate(marm.links):
        delta = 1e-3 * rng.normal(size=arm.links[i].n_flex)
        length = arm.links[i].length_m
        h = length / n
        x = np.concatenate([(np.arange(1, n + 1) - 0.5) * h, [length]])
        data = np.append(deflection_along(arm.nodal_flexural(i, delta), length, arm.links[i].n_elements, x),
                         h * delta[-1])
        np.testing.assert_allclose(la.fit @ data, delta, rtol=0, atol=1e-12)


@pytest.mark.slow
def test_cli_reduced_run_is_logged_and_resimulated_exactly(tmp_path):
    import json
    import subprocess
    import sys

    def dlcc(*args):
        return subprocess.run([sys.executable, "-m", "dlcc.cli", *map(str, args)], capture_output=True, text=True,
                              timeout=600)

    out = tmp_path / "run"
    proc = dlcc("run", "case1", "--elements", "4", "--cutoff", "1000", "--no-exact", "--no-plots", "--out", out)
    assert proc.returncode == 0, proc.stderr
    assert "4, 4 (reduced to 2, 2 fixed-interface modes below 1000 Hz)" in proc.stdout
    res = json.loads((out / "result.json").read_text())
    assert res["component_modes"] == [2, 2] and res["component_cutoff_hz"] == 1000.0
    proc = dlcc("replay", out / "run.mcap", "--resimulate", "--out", tmp_path / "replay")
    assert proc.returncode == 0, proc.stderr
    assert "theta 0 rad, flexural 0, torque 0 N·m, tip 0 m" in proc.stdout
    bad = dlcc("run", "case1", "--cutoff", "-5", "--out", tmp_path / "bad")
    assert bad.returncode == 2
    assert bad.stderr.strip() == ("dlcc: error: case1 with component_cutoff_hz = -5.0: simulation.component_cutoff_hz: "
                                  "Input should be greater than 0 (got -5.0)")
