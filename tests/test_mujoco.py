"""MuJoCo cross-check: the rod against beam theory, the generated model, and agreement with the analytic model."""

from __future__ import annotations

import json

import mujoco
import numpy as np
import pytest

from dlcc.case import load_case, models_dir
from dlcc.cli import main
from dlcc.errors import DlccError
from dlcc.problem import build_problem
from dlcc.simulation import simulate
from fem_model.modes import euler_bernoulli_frequencies_hz
from mujoco_sim import settings_for
from mujoco_sim.mjcf import build_mjcf
from mujoco_sim.model import implicitfast_step_limit_s
from mujoco_sim.rod import cantilever_frequency_hz, cantilever_tip_deflection
from mujoco_sim.simulate import simulate_mujoco


@pytest.fixture(scope="module")
def case1():
    return load_case("case1")


@pytest.mark.parametrize("link_model", ["flex", "hinge_chain"])
@pytest.mark.parametrize("segments", [10, 20])
def test_rod_static_tip_deflection_and_slope(case1, segments, link_model):
    """Tip force F on a clamped rod: w = F L³ / 3EI, w' = F L² / 2EI (Euler–Bernoulli).

    The midpoint vertex (flex) or hinge (chain) layout makes the slope exact and the deflection
    1 − 1/(4 n²) (midpoint rule for the compliance integral); tolerance 1e-5 covers the
    static-settling residual and the follower load's O(slope²).
    """
    link = case1[0].links[0]
    ei = link.youngs_modulus_pa * link.area_moment_m4
    force = 10.0
    settings = settings_for(case1[0], segments_per_link=segments, link_model=link_model)
    w, slope = cantilever_tip_deflection(link, settings, force)
    assert w / (force * link.length_m**3 / (3 * ei)) == pytest.approx(1 - 1 / (4 * segments**2), abs=1e-5)
    assert slope / (force * link.length_m**2 / (2 * ei)) == pytest.approx(1.0, abs=1e-5)


@pytest.mark.parametrize("link_model", ["flex", "hinge_chain"])
def test_rod_first_frequency_within_one_percent_of_euler_bernoulli(case1, link_model):
    """Issue target: the default resolution (10 segments) is within 1 % of the clamped–free E-B frequency.

    Measured +0.48 % (flex), +0.23 % (hinge chain). The rod's I enters through the radius (4 I / π)^¼
    or the hinge stiffness EI / h; the static test above checks the stiffness that results, this one
    the mass distribution as well.
    """
    case = case1[0]
    link = case.links[0]
    eb = euler_bernoulli_frequencies_hz(link.length_m, link.mass_per_length_kg_m,
                                        link.youngs_modulus_pa * link.area_moment_m4, 1)[0]
    f = cantilever_frequency_hz(link, settings_for(case, link_model=link_model))
    assert abs(f / eb - 1) < 0.01


@pytest.mark.parametrize("link_model", ["flex", "hinge_chain"])
def test_generated_model_mass_lengths_and_names(case1, link_model):
    case = case1[0]
    payload = 0.5
    model = mujoco.MjModel.from_xml_string(build_mjcf(case, payload, settings_for(case, link_model=link_model)))
    base = model.body("base").id
    arm_mass = model.body_subtreemass[base] - model.body_mass[base]
    expected = sum(lk.mass_per_length_kg_m * lk.length_m + lk.hub_mass_kg for lk in case.links) + payload
    assert arm_mass == pytest.approx(expected, rel=1e-12)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    # straight arm along x at zero joint angles: joint 2 at L1, end effector at L1 + L2
    assert data.xpos[model.body("tip1").id][0] == pytest.approx(case.links[0].length_m)
    assert data.site_xpos[model.site("end_effector").id][0] == pytest.approx(
        case.links[0].length_m + case.links[1].length_m)
    assert model.nflex == (2 if link_model == "flex" else 0)
    # each link model under its default integrator: MuJoCo integrates flex elasticity implicitly only under `discrete`
    expected_integrator = "mjINT_DISCRETE" if link_model == "flex" else "mjINT_IMPLICITFAST"
    assert model.opt.integrator == getattr(mujoco.mjtIntegrator, expected_integrator)
    if link_model == "hinge_chain":  # EI / h springs, one per segment
        ei, h = case.links[0].youngs_modulus_pa * case.links[0].area_moment_m4, case.links[0].length_m / 10
        assert model.jnt_stiffness[model.joint("link1_h1").id] == pytest.approx(ei / h, rel=1e-12)


def test_committed_mjcf_files_are_current():
    """models/<case>.xml must be what `dlcc mjcf` writes now (regenerate with `dlcc mjcf --out models`)."""
    for name in ("case1", "case2", "case3"):
        case, _ = load_case(name)
        committed = (models_dir() / f"{name}.xml").read_text()
        assert committed == build_mjcf(case, case.dlcc.initial_payload_kg, settings_for(case)), \
            f"models/{name}.xml is stale: run `dlcc mjcf --out models`"


def test_torque_replay_agrees_with_the_analytic_model_and_base_tracks(case1):
    """Open-loop replay of the analytic torques on MuJoCo over the first 0.5 s of case 1.

    Targets of issue 3: deviation NRMSE ≤ 0.10 and peak deviation within 5 % (measured over 0.5 s:
    0.0017 and 0.1 %). The tip deviation is mostly the arm's rigid motion, so the links' own elastic tip
    deflections are compared too: measured peak +0.6 % and −3.3 %, NRMSE 0.004 and 0.025 (links 1, 2), bound 8 %
    and 0.10; an analytic arm 20 % stiffer than MuJoCo's is 14–19 % off in peak and 0.54–0.55 in NRMSE (its
    ringing out of phase), which no other bound here sees. The base must track its path to well below the tip
    deviation: measured 1e-7 m, bound 1e-6 m. Base force against the analytic one: RMS difference measured 6 %
    (x) and 2 % (y) of the analytic RMS, bound 8 %; at t = 0 it must not carry the armature's inertia (it did
    once: 5 kN; measured 0.12 N, bound 1 N).
    """
    case, text = case1
    problem = build_problem(case, text, n_elements=2)
    a = simulate(problem, 0.5)
    r = simulate_mujoco(problem, 0.5, control="torque_replay", torque_source=a, duration_s=0.5)
    assert r.completed and r.engine == "mujoco"
    k = len(r.t_s)
    np.testing.assert_allclose(r.t_s, a.t_s[:k], atol=1e-12)
    da, dm = a.deviation_m[:k], r.deviation_m
    peak = np.hypot(*da.T).max()
    assert np.sqrt(np.mean(np.sum((da - dm) ** 2, axis=1))) / peak < 0.10
    assert abs(r.peak_deviation_m / peak - 1) < 0.05
    assert r.extras["base_tracking_error_m"] < 1e-6
    fa, fm = a.base_force_n[:k], r.base_force_n
    assert np.all(np.sqrt(np.mean((fa - fm) ** 2, axis=0)) < 0.08 * np.sqrt(np.mean(fa**2, axis=0)))
    assert np.abs(fm[0] - fa[0]).max() < 1.0
    # the joint angles of the two engines under the same torques stay within 1 mrad (measured 0.13 mrad)
    th = problem.arm.theta_index
    assert np.abs(r.q[:, th] - a.q[:k, th]).max() < 1e-3
    for i in range(problem.arm.n_links):  # each link's tip deflection, the last but one of its coordinates
        tip = problem.arm.link_flex_slice(i).stop - 2
        wa, wm = a.q[:k, tip], r.q[:, tip]
        peak_m = np.abs(wa).max()
        assert abs(np.abs(wm).max() / peak_m - 1) < 0.08, f"link {i + 1}"
        assert np.sqrt(np.mean((wa - wm) ** 2)) / peak_m < 0.10, f"link {i + 1}"


@pytest.mark.slow
@pytest.mark.parametrize(("link_model", "integrator"),
                         [("flex", "discrete"), ("hinge_chain", "discrete"), ("hinge_chain", "implicitfast")])
def test_ideal_closed_loop_agrees_with_the_analytic_closed_loop(case1, link_model, integrator):
    """Joint servos along θ_d on MuJoCo vs the analytic closed loop (θ ≡ θ_d there), case 1, first 0.5 s.

    Issue-3 targets: deviation NRMSE ≤ 0.10, peak within 5 %. Measured for the flex rods at the defaults
    (10 segments, h = 2e-5 s) over the whole 2 s: NRMSE 0.018, peak −3.8 %, torque NRMSE 0.025 / 0.040; the
    torque bound here (0.10) is 2.5× that. Joint tracking error of the servo ≤ 2e-5 rad (measured 1e-5).
    The hinge chain at the same resolution must meet the same targets (it maps to the analytic
    coordinates by its exact planar kinematics), under either integrator at its default step. The torque
    bound also checks that the servo torque is reconstructed as each integrator applies it: read from the
    end-of-step position under `implicitfast`, which is explicit in position, it was off by NRMSE 2.1.
    """
    case, text = case1
    problem = build_problem(case, text, n_elements=2)
    a = simulate(problem, 0.5)
    settings = settings_for(case, link_model=link_model, integrator=integrator)
    r = simulate_mujoco(problem, 0.5, settings, control="joint_servo", duration_s=0.5)
    assert r.extras["integrator"] == integrator
    assert r.completed
    k = len(r.t_s)
    da, dm = a.deviation_m[:k], r.deviation_m
    peak = np.hypot(*da.T).max()
    assert np.sqrt(np.mean(np.sum((da - dm) ** 2, axis=1))) / peak < 0.10
    assert abs(r.peak_deviation_m / peak - 1) < 0.05
    tau_nrmse = np.sqrt(np.mean((a.torque_nm[:k] - r.torque_nm) ** 2, axis=0)) / np.abs(a.torque_nm[:k]).max(0)
    assert np.all(tau_nrmse < 0.10)
    assert r.extras["joint_tracking_error_rad"] < 2e-5


def test_paper_controller_on_mujoco_diverges_and_says_when(case1):
    """The paper's controller on the MuJoCo state, case 1 shortened to 0.2 s, no load (docs/mujoco.md).

    The analytic closed loop of the same case completes; on MuJoCo the flexural dynamics blow up
    (measured: link 2 beyond 10 % of its length at t = 0.047 s). The run must stop there with a
    status and a message naming time and link, with finite, truncated outputs — never NaNs.
    """
    import tomllib

    from dlcc.case import parse_case

    data = tomllib.loads(case1[1])
    data["path"]["duration_s"] = 0.2
    problem = build_problem(parse_case(data), n_elements=1)
    assert simulate(problem, 0.0).completed
    r = simulate_mujoco(problem, 0.0)
    assert r.status == "diverged"
    assert "t = " in r.message and "link" in r.message
    assert 0.0 < r.t_s[-1] < 0.2 and len(r.t_s) == len(r.torque_nm) == len(r.tip_m)
    assert np.all(np.isfinite(r.q)) and np.all(np.isfinite(r.torque_nm)) and np.all(np.isfinite(r.base_force_n))


def test_bad_mujoco_settings_are_one_message(tmp_path):
    """A time step the control period is not a multiple of: exit 2, the field and value named, no traceback."""
    import subprocess
    import sys

    proc = subprocess.run([sys.executable, "-m", "dlcc.cli", "validate", "case1", "--timestep", "3e-5",
                           "--out", str(tmp_path / "v")], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 2
    assert "mujoco.control_period_s" in proc.stderr and "3e-05" in proc.stderr
    assert "Traceback" not in proc.stderr
    assert not (tmp_path / "v" / "mujoco.mcap").exists()


@pytest.mark.parametrize("segments", [2, 201])
def test_a_segment_count_beyond_the_schemas_bounds_is_refused_by_the_api_too(case1, segments):
    """The case schema bounds mujoco.segments_per_link to 3–200; settings_for, which the Python API and --segments
    reach, applies the same bounds (only the command line checked the upper one)."""
    with pytest.raises(DlccError, match=f"segments_per_link must be between 3 and 200, got {segments}"):
        settings_for(case1[0], segments_per_link=segments)


def test_implicitfast_step_limit_predicts_where_mujoco_blows_up(case1):
    """The linearized step map's limit (:func:`implicitfast_step_limit_s`) against MuJoCo itself.

    Case 1's hinge chain at 10 segments, no servo: from small random link velocities, 4000 steps at 3 %
    below the predicted limit stay bounded (the energy only redistributes, measured growth 1.8×), 3 %
    above it MuJoCo flags an unstable acceleration. The limit is ω_max-bound (2.77e-5 s here).
    """
    case = case1[0]
    model = mujoco.MjModel.from_xml_string(build_mjcf(case, 0.0, settings_for(case)))
    limit = implicitfast_step_limit_s(model)
    assert 2.0e-5 < limit < 3.5e-5
    for factor, stable in ((0.97, True), (1.03, False)):
        model.opt.timestep = factor * limit
        data = mujoco.MjData(model)
        data.qvel[3:] = 1e-3 * np.random.default_rng(0).standard_normal(model.nv - 3)
        start = np.abs(data.qvel).max()
        mujoco.mj_step(model, data, 4000)
        blew_up = data.warning[mujoco.mjtWarning.mjWARN_BADQACC].number > 0
        assert blew_up != stable
        if stable:
            assert np.abs(data.qvel).max() < 10 * start


def test_a_step_beyond_the_stability_limit_is_one_message(case1, tmp_path):
    """implicitfast at h = 5e-5 s on case 1 (limit 2.8e-5 s): a DlccError naming the field, the value and the
    limit, from the Python API and before `dlcc validate` writes anything."""
    case, text = case1
    problem = build_problem(case, text, n_elements=1)
    with pytest.raises(DlccError, match=r"mujoco\.timestep_s = 5e-05 s .*implicitfast.* 2\.7\de-05 s"):
        simulate_mujoco(problem, 0.0, settings_for(case, timestep_s=5e-5), control="joint_servo")
    assert main(["validate", "case1", "--timestep", "5e-5", "--out", str(tmp_path / "v")]) == 2
    assert not (tmp_path / "v").exists()
    assert main(["validate", "case1", "--elements", "0", "--out", str(tmp_path / "w")]) == 2
    assert not (tmp_path / "w").exists()


def test_reference_at_control_instants_a_rounding_error_past_the_end_is_the_last_one():
    """k × period can exceed the path's duration by a rounding error (0.7 s at 0.5 ms: 0.7000000000000001 s). Such
    an instant is the end of the path, never a row left uninitialised (it once held 1e-284 or NaN)."""
    from mujoco_sim.simulate import interpolated_reference_rows, reference_rows
    from tests.cases import reduced_problem

    p = reduced_problem("case1", duration_s=0.7)
    t = np.arange(1401) * 5e-4
    assert t[-1] > p.duration_s
    rows = interpolated_reference_rows(p, t)
    assert np.all(np.isfinite(rows))
    np.testing.assert_allclose(rows[-1], reference_rows(p, np.array([p.duration_s]))[0], rtol=0, atol=1e-9)


@pytest.mark.slow
def test_validate_command_writes_json_figures_and_logs(tmp_path):
    """`dlcc validate` end to end on case 1 shortened to 0.2 s, paper method only, 1 element."""
    src = (models_dir() / "case1.toml").read_text().replace("duration_s = 2.0", "duration_s = 0.2")
    case_file = tmp_path / "short.toml"
    case_file.write_text(src)
    out = tmp_path / "val"
    assert main(["validate", str(case_file), "--out", str(out), "--elements", "1", "--no-exact"]) == 0
    res = json.loads((out / "validation.json").read_text())
    for mode in ("joint_servo", "torque_replay", "closed_loop"):
        for label in ("no_load", "initial_load"):
            m = res[mode][label]
            assert {"analytic", "mujoco"} <= set(m["peak_deviation_m"])
            assert len(m["torque_nrmse"]) == 2 and m["base_tracking_error_m"] < 1e-4
            assert {"analytic", "mujoco"} <= set(m["timing_s"])
    assert res["torque_replay"]["initial_load"]["deviation_nrmse"] < 0.10
    assert res["joint_servo"]["initial_load"]["deviation_nrmse"] < 0.10
    f = res["first_clamped_frequency_hz"][0]
    assert abs(f["mujoco_rel"]) < 0.01 and abs(f["analytic_rel"]) < 0.01
    assert {"analytic", "mujoco_joint_servo", "mujoco_closed_loop"} <= set(res["dlcc"])
    assert (out / "validation_initial_load.png").stat().st_size > 10_000
    # the integration chosen on the model validated (1 element per link: fastest mode 451 Hz, the exponential
    # method), at its validation tolerances; no run fell back
    assert res["analytic_integration"] == {"method": "exprb43", "rtol": 1e-6, "atol": 1e-8, "fallbacks": {}}

    from dlcc.log.reader import read_log

    log = read_log(out / "mujoco.mcap")
    assert log.error is None and log.status == "completed"
    assert any(t.startswith("/mujoco/initial_load/") for t in log.channels)
    assert any(t.startswith("/mujoco/torque_replay_initial_load/") for t in log.channels)
    # MuJoCo runs re-run on MuJoCo from the log alone, identically (deterministic engine, same settings)
    from dlcc.log.replay import describe
    from dlcc.log.replay import resimulate as resimulate_analytic_only
    from mujoco_sim.replay import SUMMARY_FORMATTERS, resimulate

    with pytest.raises(DlccError, match="ran on 'mujoco': re-running it needs that engine's resimulator"):
        resimulate_analytic_only(log)
    # the analytic log records that integration: its runs re-run from the log alone, to the bit
    for label, d in resimulate_analytic_only(read_log(out / "analytic.mcap")).items():
        assert d["theta_rad"] == 0.0 and d["torque_nm"] == 0.0, (label, d)
    assert "first clamped frequency [Hz]" in describe(log, SUMMARY_FORMATTERS)
    diffs = resimulate(log)
    assert {"initial_load", "torque_replay_initial_load", "closed_loop_initial_load"} <= set(diffs)
    for label, d in diffs.items():
        assert d["theta_rad"] < 1e-9 and d["tip_m"] < 1e-9, (label, d)
    # analytic and MuJoCo logs pair their runs by name
    assert main(["replay", str(out / "analytic.mcap"), str(out / "mujoco.mcap"), "--out", str(out / "ov")]) == 0
    assert (out / "ov" / "deviation_overlay.png").is_file()
    assert any(a.endswith(".xml") for a in log.attachments)


@pytest.mark.slow
def test_validate_integrates_the_model_it_validates_with_that_models_method(tmp_path):
    """The analytic integration of `dlcc validate` is chosen on the model given by --elements and --cutoff: on case 1
    with links 10 times softer (I = 5.5e-9 m⁴), one unreduced element per link has its fastest mode at 143 Hz, below
    the exponential method's range, so the paper's law runs DOP853 at the validation's 1e-7 (the default 8-element
    model would run the exponential method, test above)."""
    src = (models_dir() / "case1.toml").read_text().replace("duration_s = 2.0", "duration_s = 0.2")
    assert src.count("area_moment_m4 = 5.5e-8") == 2
    case_file = tmp_path / "soft.toml"
    case_file.write_text(src.replace("area_moment_m4 = 5.5e-8", "area_moment_m4 = 5.5e-9"))
    out = tmp_path / "val"
    assert main(["validate", str(case_file), "--out", str(out), "--elements", "1", "--cutoff", "inf", "--no-exact",
                 "--no-mujoco-dlcc", "--no-plots"]) == 0
    res = json.loads((out / "validation.json").read_text())
    assert res["analytic_integration"] == {"method": "dop853", "rtol": 1e-7, "atol": 1e-9, "fallbacks": {}}


def test_closed_loop_base_force_agrees_with_the_analytic_model(case1):
    """The base force of a closed-loop MuJoCo run (joint PD in the drive, base set-point held per period).

    It is the momentum change of everything on the base over each period, so the held set-point's swing of the
    drive force inside a period (~1e5 N on the 1e4 kg armature) does not enter it. Bound as for the torque
    replay: RMS difference within 8 % of the analytic RMS over the first 0.5 s of case 1, from t = 10 ms on: the
    start-up transient (a 300 N analytic spike at t = 0 that decays within milliseconds) is sampled instantaneously
    by the analytic model and averaged over each 0.5 ms period by MuJoCo.
    """
    from dlcc.case import with_controller

    case, text = with_controller(*case1, "joint_pd")
    problem = build_problem(case, text)
    a = simulate(problem, 0.5)
    r = simulate_mujoco(problem, 0.5, duration_s=0.5)
    assert r.completed
    k = len(r.t_s)
    after = r.t_s >= 0.01
    fa, fm = a.base_force_n[:k][after], r.base_force_n[after]
    assert np.all(np.sqrt(np.mean((fa - fm) ** 2, axis=0)) < 0.08 * np.sqrt(np.mean(fa**2, axis=0)))


def test_a_rollout_that_mujoco_stops_is_reported_with_its_time(case1):
    """A non-finite replayed torque from t = 0.1 s: MuJoCo ends the rollout (and forgets its warnings); the run must
    say diverged near 0.1 s, not return a frozen trajectory as completed."""
    import dataclasses

    case, text = case1
    problem = build_problem(case, text)
    a = simulate(problem, 0.5)
    tau = a.torque_nm.copy()
    tau[a.t_s >= 0.1] = np.nan
    bad = dataclasses.replace(a, torque_nm=tau)
    r = simulate_mujoco(problem, 0.5, control="torque_replay", torque_source=bad, duration_s=0.3)
    assert r.status == "diverged" and "MuJoCo stopped the run" in r.message
    assert 0.09 <= r.t_s[-1] <= 0.1
    assert np.all(np.isfinite(r.tip_m)) and np.all(np.isfinite(r.torque_nm[:-1]))


def test_comparison_of_a_run_stopped_before_its_first_sample_has_no_ratio():
    """MuJoCo diverging at t = 0 leaves one sample: no peak to divide by, None instead of a ZeroDivisionError."""
    from dlcc.simulation import SimulationResult
    from mujoco_sim.validate import Comparison

    def result(k: int, engine: str) -> SimulationResult:
        z2, zn = np.zeros((k, 2)), np.zeros((k, 4))
        end = (k - 1) / 10
        tip = np.stack([np.linspace(0.0, 0.01 * end, k), np.zeros(k)], axis=1)  # on the path at t = 0
        return SimulationResult("completed" if k > 1 else "diverged", "", 0.5, 0.5, np.linspace(0, 0.1 * end, k),
                                zn, zn, zn, z2, z2 + 1, z2 - 1, tip, z2, z2, z2, engine=engine)

    analytic = result(11, "analytic")
    m = Comparison("initial_load", 0.5, analytic, result(1, "mujoco")).metrics()
    assert m["peak_deviation_rel"] is None and m["deviation_nrmse"] is None
    assert m["mujoco_status"] == "diverged"
    same = Comparison("initial_load", 0.5, analytic, result(11, "mujoco")).metrics()
    assert same["peak_deviation_rel"] == 0.0 and same["deviation_nrmse"] == 0.0


def test_validation_tightens_the_analytic_tolerances_unless_the_case_sets_them():
    """The torque replay drives MuJoCo open loop with the analytic torques, so validate integrates its analytic side
    tighter than a design run, with the method "auto" chooses on the validation model: the exponential method at
    rtol 1e-6 / atol 1e-8 for the paper's law, the joint PD and the finite-element feed-forward (its paper's-law
    table too), still under "auto" (its fallback kept); DOP853 at 1e-7 / 1e-9 on a model too soft for the paper's
    law. Tolerances the case sets are the case author's choice and are kept; a method the
    case names is kept too and gets its own tolerances; a case that sets only rtol gets atol = rtol / 100, as in
    every run."""
    from dlcc.case import parse_case
    from dlcc.controllers.law import FEEDBACK_LINEARIZATION
    from dlcc.problem import case_arm
    from dlcc.simulation import EXPONENTIAL_FROM_HZ, fastest_link_mode_hz, integration_method, integration_tolerances
    from mujoco_sim.validate import ANALYTIC_CUTOFF_HZ, ANALYTIC_ELEMENTS, VALIDATION_TOLERANCES, validation_case
    from tests.cases import case_dict

    def validation_arm(case):
        return case_arm(case, ANALYTIC_ELEMENTS, ANALYTIC_CUTOFF_HZ)

    assert VALIDATION_TOLERANCES == {"dopri5": (1e-7, 1e-9), "dop853": (1e-7, 1e-9), "exprb43": (1e-6, 1e-8)}
    plain = validation_case(load_case("case2")[0])
    assert (plain.simulation.method, plain.simulation.rtol, plain.simulation.atol) == ("auto", 1e-6, 1e-8)
    assert integration_method(plain, arm=validation_arm(plain)) == "exprb43"
    data = case_dict("case2")
    data["simulation"] = {"rtol": 1e-5}
    own = validation_case(parse_case(data))
    assert (own.simulation.method, own.simulation.rtol, own.simulation.atol) == ("auto", 1e-5, None)
    assert integration_tolerances(own, "exprb43") == pytest.approx((1e-5, 1e-7))  # rtol / 100, as in every run
    data["simulation"] = {"atol": 3e-9}
    own = validation_case(parse_case(data)).simulation
    assert (own.method, own.rtol, own.atol) == ("auto", 1e-6, 3e-9)
    data["simulation"] = {"method": "exprb43"}
    named = validation_case(parse_case(data)).simulation
    assert (named.method, named.rtol, named.atol) == ("exprb43", 1e-6, 1e-8)
    data["simulation"] = {"method": "dop853"}
    named = validation_case(parse_case(data)).simulation
    assert (named.method, named.rtol, named.atol) == ("dop853", 1e-7, 1e-9)
    # a case rebuilt from a dump (every field looks set, as in `--controller` on a changed case) is the same
    dumped = parse_case(load_case("case2")[0].model_dump(mode="json", exclude_none=True))
    assert validation_case(dumped).simulation == plain.simulation
    # the joint PD runs the exponential method, as the paper's law, at its 1e-6 ("auto" kept for the fallback); the
    # feed-forward keeps its Runge-Kutta pair, written down, at 1e-7
    pd = validation_case(parse_case({**case_dict("case2"), "control": {"type": "joint_pd"}}))
    assert (pd.simulation.method, pd.simulation.rtol, pd.simulation.atol) == ("auto", 1e-6, 1e-8)
    ff = validation_case(parse_case({**case_dict("case2"), "control": {"type": "fe_feedforward_pd"}}))
    assert (ff.simulation.method, ff.simulation.rtol, ff.simulation.atol) == ("auto", 1e-6, 1e-8)
    assert integration_method(ff, arm=validation_arm(ff)) == "exprb43"
    assert integration_method(ff, law_kind=FEEDBACK_LINEARIZATION) == "exprb43"  # its paper's-law table too
    # links 10 times softer (case 1 at I = 5.5e-9 m⁴): one element per link, unreduced, has its fastest mode at
    # 143 Hz, below the exponential method's range; the validation model, 8 elements reduced below 1000 Hz, does not
    soft_data = case_dict("case1")
    for lk in soft_data["links"]:
        lk["area_moment_m4"] = 5.5e-9
    soft_case = parse_case(soft_data)
    one = case_arm(soft_case, 1, float("inf"))
    assert fastest_link_mode_hz(one) < EXPONENTIAL_FROM_HZ < fastest_link_mode_hz(validation_arm(soft_case))
    soft = validation_case(soft_case, 1, float("inf")).simulation
    assert (soft.method, soft.rtol, soft.atol) == ("dop853", 1e-7, 1e-9)
    assert validation_case(soft_case).simulation.method == "auto"


def test_mujoco_warnings_leave_no_log_file_in_the_working_folder(tmp_path):
    """MuJoCo appends its warnings to MUJOCO_LOG.TXT in the current folder unless told not to; the package tells it
    (its output goes only into the folder the user chose). An unstable step warns, in a fresh process here."""
    import subprocess
    import sys

    script = (
        "import mujoco, mujoco_sim.simulate\n"
        "m = mujoco.MjModel.from_xml_string('<mujoco><worldbody><body><joint type=\"hinge\"/>"
        "<geom size=\"0.1\"/></body></worldbody></mujoco>')\n"
        "d = mujoco.MjData(m)\nd.qvel[:] = 1e30\nmujoco.mj_step(m, d)\n")
    proc = subprocess.run([sys.executable, "-c", script], cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert "WARNING" in proc.stderr + proc.stdout  # the warning itself still shows, on the console
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()
