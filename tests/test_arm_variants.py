"""Arms other than the paper's: one and three links, structural damping."""

from __future__ import annotations

import copy

import numpy as np
import pytest
from scipy.linalg import eigh

from dlcc.case import parse_case
from dlcc.problem import build_problem
from dlcc.simulation import simulate
from fem_model.arm import LinkSpec, link_damping
from fem_model.beam import link_integrals
from tests.cases import case_dict


@pytest.mark.parametrize("n_links", [1, 3])
def test_joint_space_reference_drives_any_number_of_links(n_links):
    data = copy.deepcopy(case_dict("case1"))
    link = data["links"][0]
    data["links"] = [copy.deepcopy(link) for _ in range(n_links)]
    data["path"].pop("end_effector")
    data["path"]["duration_s"] = 0.5
    data["path"]["joints"] = [{"type": "sinusoid", "amplitude": 0.3, "frequency_hz": 1.0, "offset": 0.2 * k}
                              for k in range(n_links)]
    p = build_problem(parse_case(data))
    run = simulate(p, 0.3)
    assert run.completed and run.torque_nm.shape[1] == n_links
    err = run.q[:, p.arm.theta_index] - p.joint_ref[:, 0]
    assert np.abs(err).max() < 1e-7


def test_the_payloads_gyration_radius_gives_the_tip_inertia_of_the_frequency_equation():
    """One link, joint locked, carrying m with gyration radius k: the clamped–free beam with tip mass m and rotary
    inertia m k² (Blevins' frequency equation); 16 elements: discretization error < 2e-4 (tests/test_beam.py)."""
    from fem_model.modes import euler_bernoulli_frequencies_hz, locked_joint_frequencies_hz

    data = copy.deepcopy(case_dict("case1"))
    link = data["links"][0]
    link["n_elements"] = 16
    data["links"] = [link]
    data["path"].pop("end_effector")
    data["path"]["joints"] = [{"type": "sinusoid", "amplitude": 0.3, "frequency_hz": 1.0}]
    data["dlcc"]["payload_gyration_radius_m"] = 0.3
    p = build_problem(parse_case(data))
    arm = p.arm_with_payload(0.8)
    fe = locked_joint_frequencies_hz(arm, np.zeros(arm.n_q))[:3]
    ei = link["youngs_modulus_pa"] * link["area_moment_m4"]
    rho_a, length = link["mass_per_length_kg_m"], link["length_m"]
    exact = euler_bernoulli_frequencies_hz(length, rho_a, ei, 3, 0.8, 0.8 * 0.3**2)
    np.testing.assert_allclose(fe, exact, rtol=2e-4)
    point_mass = euler_bernoulli_frequencies_hz(length, rho_a, ei, 3, 0.8, 0.0)
    assert np.all(np.abs(point_mass / exact - 1.0) > 1e-2)  # the inertia moves every frequency: the test sees it


def test_modal_damping_gives_the_requested_ratio_on_every_mode():
    spec = LinkSpec(1.2, 0.8, 2e11, 5.5e-8, n_elements=4, damping_ratio=0.05, damping_stiffness_s=1e-4)
    g = link_integrals(1.2, 0.8, spec.flexural_rigidity_nm2, 4)
    w2, phi = eigh(g.stiffness_matrix, g.mass_matrix)
    modal = phi.T @ link_damping(spec, g) @ phi
    omega = np.sqrt(w2)
    # β K adds β ω² on the diagonal; the modal part adds 2 ζ ω
    np.testing.assert_allclose(np.diag(modal), 2 * 0.05 * omega + 1e-4 * w2, rtol=1e-9)
    np.testing.assert_allclose(modal - np.diag(np.diag(modal)), 0.0, atol=1e-9 * np.abs(modal).max())


def test_damping_reduces_the_ringing_of_the_closed_loop():
    runs = []
    for zeta in (0.0, 0.05, 0.2):
        data = copy.deepcopy(case_dict("case1"))
        data["path"]["duration_s"] = 1.0
        for lk in data["links"]:
            lk["damping_ratio"] = zeta
        runs.append(simulate(build_problem(parse_case(data)), 0.5))
    late = runs[0].t_s > 0.5
    peaks = [r.deviation_norm_m[late].max() for r in runs]
    # the free ringing decays, the forced response to the 2 Hz sine stays (measured 12.9, 10.6, 7.4 mm)
    assert peaks[0] > peaks[1] > peaks[2] and peaks[1] < 0.9 * peaks[0] and peaks[2] > 0.3 * peaks[0]
