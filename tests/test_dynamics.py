"""The mass matrix and velocity terms against independent computations."""

from __future__ import annotations

import ast

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from fem_model.arm import LinkSpec, build_arm
from fem_model.beam import GAUSS_W, GAUSS_X
from fem_model.dynamics import evaluate, kinetic_energy, mass_matrix, strain_energy
from fem_model.shapes import link_points


@pytest.fixture(scope="module")
def arm():
    return _arm_of(2)


def _frames(arm, q):
    """Joint origins and link angles by position-level kinematics (independent of the kernel)."""
    origins, phis, phi = [q[:2]], [], 0.0
    for i, s in enumerate(arm.links):
        phi += q[arm.theta_index[i]]
        phis.append(phi)
        d = q[arm.link_flex_slice(i)]
        c, sn = np.cos(phi), np.sin(phi)
        origins.append(origins[-1] + np.array([c * s.length_m - sn * d[-2], sn * s.length_m + c * d[-2]]))
        phi += d[-1]
    phis.append(phi)
    return origins, phis


def kinetic_energy_by_quadrature(arm, q, qd, eps=1e-6):
    """½ ∫ ρA |ṙ|² dx with ṙ from central differences of positions, plus hubs and payload."""
    total = 0.0
    for i, s in enumerate(arm.links):
        le = s.length_m / s.n_elements
        xf = np.concatenate([(e + 0.5 * (GAUSS_X + 1)) * le for e in range(s.n_elements)]) / s.length_m
        w = np.tile(0.5 * GAUSS_W * le, s.n_elements)
        v = (link_points(arm, q + eps * qd, xf)[i] - link_points(arm, q - eps * qd, xf)[i]) / (2 * eps)
        total += 0.5 * s.mass_per_length_kg_m * np.sum(w * np.sum(v * v, axis=1))
    op, pp = _frames(arm, q + eps * qd)
    om, pm = _frames(arm, q - eps * qd)
    for i, s in enumerate(arm.links):
        v, w = (op[i] - om[i]) / (2 * eps), (pp[i] - pm[i]) / (2 * eps)
        total += 0.5 * s.hub_mass_kg * v @ v + 0.5 * s.hub_inertia_kg_m2 * w**2
    v, w = (op[-1] - om[-1]) / (2 * eps), (pp[-1] - pm[-1]) / (2 * eps)
    return total + 0.5 * arm.payload_kg * v @ v + 0.5 * arm.payload_inertia_kg_m2 * w**2


def _arm_of(n_links: int):
    """An arm of 1–3 unlike links (the fixture's two, then a third)."""
    links = [LinkSpec(1.2, 0.8, 2e11, 5.5e-8, n_elements=2, hub_mass_kg=0.3, hub_inertia_kg_m2=0.01),
             LinkSpec(1.0, 0.6, 2e11, 5.5e-8, n_elements=3, hub_mass_kg=0.2, hub_inertia_kg_m2=0.02),
             LinkSpec(0.7, 0.4, 7e10, 3.0e-8, n_elements=1, hub_mass_kg=0.1, hub_inertia_kg_m2=0.005)]
    return build_arm(links[:n_links], payload_kg=0.5, payload_inertia_kg_m2=0.003)


@pytest.mark.parametrize("n_links", [1, 2, 3])
def test_kinetic_energy_matches_quadrature_of_differenced_positions(n_links):
    """M(q) against ½ ∫ ρA |ṙ|² dx of positions computed without the kernel, for every arm length the package
    supports (the paper's feedback linearization cancels any M, so the closed-loop tests cannot see a wrong one)."""
    arm = _arm_of(n_links)
    rng = np.random.default_rng(1)
    for _ in range(5):
        q, qd = rng.normal(size=arm.n_q) * 0.3, rng.normal(size=arm.n_q)
        # central differences: error O(eps²) ~ 1e-12 relative, quadrature exact
        assert kinetic_energy(arm, q, qd) == pytest.approx(kinetic_energy_by_quadrature(arm, q, qd), rel=1e-8)


@pytest.mark.parametrize("n_links", [1, 2, 3])
def test_velocity_terms_match_finite_difference_lagrangian(n_links):
    """h = Ṁ q̇ − ½ ∂(q̇ᵀ M q̇)/∂q, from central differences of M(q)."""
    arm = _arm_of(n_links)
    rng = np.random.default_rng(2)
    q, qd = rng.normal(size=arm.n_q) * 0.3, rng.normal(size=arm.n_q)
    eps = 1e-6
    m_dot = np.zeros((arm.n_q, arm.n_q))
    d_t = np.zeros(arm.n_q)
    for k in range(arm.n_q):
        dq = np.zeros(arm.n_q)
        dq[k] = eps
        dm = (mass_matrix(arm, q + dq) - mass_matrix(arm, q - dq)) / (2 * eps)
        m_dot += dm * qd[k]
        d_t[k] = 0.5 * qd @ dm @ qd
    h_fd = m_dot @ qd - d_t
    h = evaluate(arm, q, qd)[1] - arm.stiffness_matrix() @ q
    np.testing.assert_allclose(h, h_fd, atol=1e-7 * np.abs(h_fd).max())


def test_end_effector_jacobian_and_bias_acceleration(arm):
    rng = np.random.default_rng(3)
    q, qd = rng.normal(size=arm.n_q) * 0.3, rng.normal(size=arm.n_q)
    _, _, jac, ee = evaluate(arm, q, qd)
    one = np.array([1.0])
    np.testing.assert_allclose(ee[:2], link_points(arm, q, one)[-1][0], atol=1e-14)
    eps = 1e-6
    jac_fd = np.array([(link_points(arm, q + eps * e, one)[-1][0] - link_points(arm, q - eps * e, one)[-1][0])
                       / (2 * eps) for e in np.eye(arm.n_q)]).T
    np.testing.assert_allclose(jac, jac_fd, atol=1e-8)
    jdot_qd = sum((evaluate(arm, q + eps * e, qd)[2] - evaluate(arm, q - eps * e, qd)[2]) / (2 * eps) * qd[k]
                  for k, e in enumerate(np.eye(arm.n_q))) @ qd
    np.testing.assert_allclose(ee[2:], jdot_qd, atol=1e-7)


def test_the_kernels_stiffness_gives_euler_bernoulli_tip_deflections(arm):
    """The stiffness the simulation integrates (the kernel's bias at rest, K q: nothing else acts without
    velocity or gravity), against the cantilever under a tip force F and moment M: w = F L³/3EI + M L²/2EI,
    slope F L²/2EI + M L/EI, which Hermite elements reproduce exactly (so to rounding, 1e-9 of the deflection).
    The static tests of tests/test_beam.py read the element matrices, not the kernel's arrays."""
    n = arm.n_q
    rest = np.zeros(n)
    stiffness = np.column_stack([evaluate(arm, e, rest)[1] - evaluate(arm, rest, rest)[1] for e in np.eye(n)])
    force_n, moment_nm = 3.0, 2.0
    for i, s in enumerate(arm.links):
        f = arm.link_flex_slice(i)
        load = np.zeros(f.stop - f.start)
        load[-2:] = force_n, moment_nm  # the link's last two coordinates are its tip displacement and slope
        w_tip, slope = np.linalg.solve(stiffness[f, f], load)[-2:]
        ei, length = s.youngs_modulus_pa * s.area_moment_m4, s.length_m
        expected = (force_n * length**3 / (3 * ei) + moment_nm * length**2 / (2 * ei),
                    force_n * length**2 / (2 * ei) + moment_nm * length / ei)
        np.testing.assert_allclose([w_tip, slope], expected, rtol=1e-9)


def test_mass_matrix_symmetric_positive_definite_along_a_path(case1_problem):
    from dlcc.simulation import simulate

    run = simulate(case1_problem, 0.5)
    arm = case1_problem.arm_with_payload(0.5)
    for q in run.q[:: len(run.q) // 40]:
        m = mass_matrix(arm, q)
        np.testing.assert_allclose(m, m.T, atol=1e-14)
        assert np.linalg.eigvalsh(m).min() > 0.0


@pytest.mark.slow
def test_energy_is_conserved_with_zero_torque_fixed_base_and_no_damping(arm):
    """Free vibration integrated by scipy (independent of the package's integrator)."""
    n = arm.n_q
    q, qd = np.zeros(n), np.zeros(n)  # the base coordinates (the first two) stay at rest

    def rhs(t, y):  # about 740,000 calls: no temporaries beyond what evaluate and solve need
        q[2:], qd[2:] = y[: n - 2], y[n - 2:]
        m, bias, _, _ = evaluate(arm, q, qd)
        rate = np.empty_like(y)
        rate[: n - 2] = y[n - 2:]
        rate[n - 2:] = np.linalg.solve(m[2:, 2:], -bias[2:])
        return rate

    rng = np.random.default_rng(4)
    y0 = np.concatenate([rng.normal(size=n - 2) * 1e-3, rng.normal(size=n - 2)])
    y0[arm.theta_index - 2] = [0.4, -0.9]

    def energy(y):
        q = np.concatenate([[0.0, 0.0], y[: n - 2]])
        qd = np.concatenate([[0.0, 0.0], y[n - 2:]])
        return kinetic_energy(arm, q, qd) + strain_energy(arm, q)

    sol = solve_ivp(rhs, (0, 0.3), y0, method="DOP853", rtol=1e-11, atol=1e-13, dense_output=True)
    e0 = energy(y0)
    drift = max(abs(energy(sol.sol(t)) - e0) for t in np.linspace(0, 0.3, 31)) / e0
    assert drift < 1e-8  # integration error at rtol 1e-11 over ~100 periods of the fastest mode


def test_kernel_cache_is_stamped_with_every_kernel_file(tmp_path):
    """numba's cache of a kernel must go stale when a *callee's* file changes (fem_model.kernel_cache)."""
    import pathlib

    import fem_model
    from dlcc import integrator
    from dlcc.rate_kinds import RATE_LINEARIZED
    from fem_model.kernel_cache import KERNEL_FILES, package_stamp

    root = pathlib.Path(fem_model.__file__).resolve().parent.parent
    sources = [p.resolve() for d in ("fem_model", "dlcc") for p in (root / d).rglob("*.py")]

    def compiles(line: str) -> bool:  # a kernel, or a template that dlcc.rate_kinds.ByRateKind compiles
        return line.lstrip().startswith("@njit") or "ByRateKind(" in line

    with_njit = {p for p in sources if any(compiles(line) for line in p.read_text().splitlines())}
    assert with_njit <= set(KERNEL_FILES)
    # and so is every module of the package that a kernel file imports (its constants can be compiled in, as the
    # DOPRI5 tableau's are), but the Python-side model that the kernels get as arrays and the errors Python raises
    python_side = {root / "fem_model" / "arm.py", root / "fem_model" / "errors.py"}
    for f in KERNEL_FILES:
        for node in ast.walk(ast.parse(f.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module and node.module.split(".")[0] in ("dlcc", "fem_model"):
                base = root.joinpath(*node.module.split("."))
                # `from dlcc import dop853_tableau` names a module; `from dlcc.x import y` a module's name
                names = [base / f"{a.name}.py" for a in node.names if (base / f"{a.name}.py").is_file()]
                for module in names or [base.with_suffix(".py")]:
                    assert module.resolve() in set(KERNEL_FILES) | python_side, f"{f.name} imports {module}"
    # the locator of a cached kernel, a dlcc.rate_kinds.ByRateKind's included, is the package's, whose stamp covers
    # every kernel file
    for kernel in (integrator.dop853.kernel(RATE_LINEARIZED), integrator.make_work):
        locator = kernel._cache._impl.locator
        assert type(locator).__name__ == "PackageInTreeCacheLocator"
        assert locator.get_source_stamp() == package_stamp()
    # and the stamp moves with any one file
    files = [tmp_path / "a.py", tmp_path / "b.py"]
    for f in files:
        f.write_text("x = 1\n")
    before = package_stamp(tuple(files))
    files[1].write_text("x = 22\n")
    assert package_stamp(tuple(files)) != before
