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


def _gauss_points(spec):
    """Gauss abscissae of every element of a link, as fractions of its length (k,), and their weights [m] (k,)."""
    le = spec.length_m / spec.n_elements
    xf = np.concatenate([(e + 0.5 * (GAUSS_X + 1)) * le for e in range(spec.n_elements)]) / spec.length_m
    return xf, np.tile(0.5 * GAUSS_W * le, spec.n_elements)


def kinetic_energy_by_quadrature(arm, q, qd, eps=1e-6):
    """½ ∫ ρA |ṙ|² dx with ṙ from central differences of positions, plus hubs and payload."""
    total = 0.0
    for i, s in enumerate(arm.links):
        xf, w = _gauss_points(s)
        v = (link_points(arm, q + eps * qd, xf)[i] - link_points(arm, q - eps * qd, xf)[i]) / (2 * eps)
        total += 0.5 * s.mass_per_length_kg_m * np.sum(w * np.sum(v * v, axis=1))
    op, pp = _frames(arm, q + eps * qd)
    om, pm = _frames(arm, q - eps * qd)
    for i, s in enumerate(arm.links):
        v, w = (op[i] - om[i]) / (2 * eps), (pp[i] - pm[i]) / (2 * eps)
        total += 0.5 * s.hub_mass_kg * v @ v + 0.5 * s.hub_inertia_kg_m2 * w**2
    v, w = (op[-1] - om[-1]) / (2 * eps), (pp[-1] - pm[-1]) / (2 * eps)
    return total + 0.5 * arm.payload_kg * v @ v + 0.5 * arm.payload_inertia_kg_m2 * w**2


def mass_matrix_by_quadrature(arm, q, eps=1e-6):
    """M(q) (n_q, n_q) as ∫ ρA Jᵀ J dx plus the hubs' and the payload's m Jᵀ J + I J_φᵀ J_φ, with the Jacobians
    J of every material point and J_φ of every frame's angle from central differences of positions (independent
    of the kernel: a Gram matrix, symmetric and positive semi-definite by construction)."""
    n = arm.n_q
    total = np.zeros((n, n))
    for i, s in enumerate(arm.links):
        xf, w = _gauss_points(s)
        jac = np.stack([(link_points(arm, q + eps * e, xf)[i] - link_points(arm, q - eps * e, xf)[i]) / (2 * eps)
                        for e in np.eye(n)], axis=-1)  # (k, 2, n)
        total += s.mass_per_length_kg_m * np.einsum("k,kan,kam->nm", w, jac, jac)
    plus, minus = zip(*((_frames(arm, q + eps * e), _frames(arm, q - eps * e)) for e in np.eye(n)), strict=True)
    origin_jac = [np.column_stack([(p[0][j] - m[0][j]) / (2 * eps) for p, m in zip(plus, minus, strict=True)])
                  for j in range(len(arm.links) + 1)]
    angle_jac = [np.array([(p[1][j] - m[1][j]) / (2 * eps) for p, m in zip(plus, minus, strict=True)])
                 for j in range(len(arm.links) + 1)]
    masses = [(s.hub_mass_kg, s.hub_inertia_kg_m2) for s in arm.links] + [(arm.payload_kg, arm.payload_inertia_kg_m2)]
    for (mass, inertia), jo, ja in zip(masses, origin_jac, angle_jac, strict=True):
        total += mass * jo.T @ jo + inertia * np.outer(ja, ja)
    return total


def momentum_rate_by_quadrature(arm, q, qd, qdd, eps=1e-4):
    """d/dt of the linear momentum [N] (2,) of the base, the links' material points, the hubs and the payload:
    Σ m r̈, each r̈ a second difference of positions along q(t ± ε) ≈ q ± ε q̇ + ε²/2 q̈ (independent of the
    kernel; truncation O(ε²), rounding about 1e-16 m / ε²)."""
    qp, qm = q + eps * qd + 0.5 * eps**2 * qdd, q - eps * qd + 0.5 * eps**2 * qdd
    total = arm.base_mass_kg * qdd[:2]
    for i, s in enumerate(arm.links):
        xf, w = _gauss_points(s)
        acc = (link_points(arm, qp, xf)[i] - 2 * link_points(arm, q, xf)[i] + link_points(arm, qm, xf)[i]) / eps**2
        total = total + s.mass_per_length_kg_m * (w @ acc)
    (op, _), (o0, _), (om, _) = _frames(arm, qp), _frames(arm, q), _frames(arm, qm)
    acc = [(a - 2 * b + c) / eps**2 for a, b, c in zip(op, o0, om, strict=True)]  # joint origins, then the tip
    for i, s in enumerate(arm.links):
        total = total + s.hub_mass_kg * acc[i]
    return total + arm.payload_kg * acc[-1]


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
        # quadrature exact; the central differences' error is their rounding, about 1e-16 / eps = 1e-10
        # relative (measured 3.6e-11 to 6e-11; their truncation, O(eps²), is below it)
        assert kinetic_energy(arm, q, qd) == pytest.approx(kinetic_energy_by_quadrature(arm, q, qd), rel=1e-8)
    # M entry by entry, hubs and payload inertia included (measured 2.5e-11 to 4.7e-11 of the largest entry)
    m = mass_matrix(arm, q)
    np.testing.assert_allclose(m, mass_matrix_by_quadrature(arm, q), atol=1e-8 * np.abs(m).max())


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
    # the differences of M carry rounding of about 1e-16 / eps = 1e-10 of its entries, times |q̇|² over n_q
    # terms: measured 1.2e-10 to 6.8e-10 of the largest h; a dropped or doubled term moves h by O(1) of it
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


def test_the_kernels_damping_gives_every_link_mode_its_ratio():
    """The damping the simulation integrates (the kernel's bias: K q + C q̇ + velocity terms quadratic in q̇, so
    half the difference of q̇ = ±e takes C e exactly) against what ``damping_ratio`` ζ and ``damping_stiffness_s``
    β mean: every mass-normalized clamped–free mode of a link gets 2 ζ ω + β ω² (ratio ζ + β ω / 2), no damping
    couples two links, and none acts on the joints or the base."""
    from scipy.linalg import eigh

    links = [LinkSpec(1.2, 0.8, 2e11, 5.5e-8, n_elements=3, damping_ratio=0.02, damping_stiffness_s=1e-5),
             LinkSpec(1.0, 0.6, 7e10, 3.0e-8, n_elements=2, damping_ratio=0.05)]
    arm = build_arm(links, payload_kg=0.5)
    q = np.random.default_rng(5).normal(size=arm.n_q) * 0.3
    damping = np.column_stack([(evaluate(arm, q, e)[1] - evaluate(arm, q, -e)[1]) / 2 for e in np.eye(arm.n_q)])
    flexural = np.zeros(arm.n_q, dtype=bool)
    for i, spec in enumerate(links):
        f = arm.link_flex_slice(i)
        flexural[f] = True
        w2, phi = eigh(arm.integrals[i].stiffness_matrix, arm.integrals[i].mass_matrix)  # Φᵀ M Φ = I
        omega = np.sqrt(w2)
        modal = phi.T @ damping[f, f] @ phi
        expected = 2 * spec.damping_ratio * omega + spec.damping_stiffness_s * omega**2
        # to rounding: measured 1.6e-12 and 4.9e-12 of the largest modal term (2.0e4 and 1.3e3 /s, the fastest modes)
        np.testing.assert_allclose(modal, np.diag(expected), atol=1e-9 * expected.max())
        others = np.ones(arm.n_q, dtype=bool)
        others[f] = False
        assert np.all(damping[f][:, others] == 0.0)  # another link's rates, the joints' and the base's
    assert np.all(damping[~flexural] == 0.0)  # joints and base: the kernel has no damping there


def test_mass_matrix_symmetric_positive_definite_along_a_path(case1_problem):
    from dlcc.simulation import simulate

    run = simulate(case1_problem, 0.5)
    arm = case1_problem.arm_with_payload(0.5)
    for q in run.q[:: len(run.q) // 40]:
        m = mass_matrix(arm, q)
        np.testing.assert_allclose(m, m.T, atol=1e-14)
        assert np.linalg.eigvalsh(m).min() > 0.0
        # entry by entry (the kinetic-energy test sees only q̇ᵀ M q̇, the symmetric part): the central differences
        # of positions at eps 1e-6 carry rounding, measured 1.9e-10 of the largest entry
        np.testing.assert_allclose(m, mass_matrix_by_quadrature(arm, q), atol=1e-8 * np.abs(m).max())


def test_base_force_is_the_rate_of_the_linear_momentum():
    """Row 1 of eq. 1 against Newton's second law for the whole system: in the plane of the arm no force acts
    but the base's (the joint torques are internal, and the model has no gravity), so the base force of a
    closed-loop run is d/dt Σ m v over the base, the links' material points, the hubs and the payload, computed
    from the run's q, q̇, q̈ by position-level kinematics alone (:func:`momentum_rate_by_quadrature`)."""
    from dlcc.case import parse_case
    from dlcc.problem import build_problem
    from dlcc.simulation import simulate
    from tests.cases import case_dict

    data = case_dict("case1")
    data["path"]["duration_s"] = 0.4
    data["base"] = {"mass_kg": 3.0}
    for link, hub_kg in zip(data["links"], (0.0, 0.4), strict=True):
        link.update(n_elements=2, hub_mass_kg=hub_kg, hub_inertia_kg_m2=0.01)
    problem = build_problem(parse_case(data))
    run = simulate(problem, 0.7)
    arm = problem.arm_with_payload(0.7)
    assert run.completed
    samples = range(0, len(run.t_s), len(run.t_s) // 25)
    newton = np.array([momentum_rate_by_quadrature(arm, run.q[i], run.qd[i], run.qdd[i]) for i in samples])
    force = run.base_force_n[list(samples)]
    # the reference's truncation error: measured 5.8e-8 of the largest force (77 N) at ε = 1e-4, 5.8e-6 at
    # 1e-3 (∝ ε²); against it, leaving out the flexural accelerations moves the force by 0.57 of it, the
    # flexural velocity terms by 0.026
    np.testing.assert_allclose(force, newton, atol=1e-6 * np.abs(newton).max())
    assert np.ptp(newton, axis=0).min() > 1.0  # the base accelerates in x and the arm swings in y: not a constant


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
