"""MCAP run logs: write → read round trip, schemas, replay, resimulation, damaged files."""

from __future__ import annotations

import dataclasses
import os
import re
import subprocess
import sys
import tomllib
from pathlib import Path

import jsonschema
import numpy as np
import pytest
from mcap.reader import make_reader

from dlcc.app import log_settings
from dlcc.log.export import channel_table, export_csv, export_parquet, scene_channels
from dlcc.log.reader import read_log, result_from_log
from dlcc.log.replay import replot, resimulate
from dlcc.log.writer import RunLog
from dlcc.report import result_dict, summary_table
from dlcc.simulation import SAMPLED_FIELDS
from dlcc.study import run_study
from tests.cases import reduced_problem


@pytest.fixture(scope="module")
def logged(tmp_path_factory):
    """A reduced case-1 study logged at full output rate and at the default 1 ms."""
    p = reduced_problem("case1", duration_s=0.3)
    study = run_study(p, exact=False)
    paths = {}
    for step in (0.0, 1e-3):
        path = tmp_path_factory.mktemp("log") / "run.mcap"
        with RunLog(path, "analytic", p.name, "# embedded\n" + _case_text(p), p.arm, log_settings(p),
                    log_step_s=step) as log:
            for label, run in study.runs.items():
                log.add_run(label, run)
            log.add_coefficients(study.coefficients)
            log.close("completed", summary=result_dict(study))
        paths[step] = path
    return p, study, paths


def _case_text(problem) -> str:
    """The reduced case as TOML text (the shipped file with the shorter duration)."""
    from dlcc.case import resolve_case_path

    return resolve_case_path("case1").read_text().replace("duration_s = 2.0", "duration_s = 0.3")


def test_round_trip_keeps_every_signal_bit_for_bit(logged):
    p, study, paths = logged
    log = read_log(paths[0.0])
    assert log.error is None and log.status == "completed"
    assert set(log.runs()) == set(study.runs)
    for label, run in study.runs.items():
        back = result_from_log(log, label, p)
        np.testing.assert_allclose(back.t_s, run.t_s, rtol=0, atol=1e-9)  # log time is integer ns
        np.testing.assert_array_equal(back.q[:, 2:], run.q[:, 2:])
        np.testing.assert_array_equal(back.torque_nm, run.torque_nm)
        np.testing.assert_array_equal(back.tip_m, run.tip_m)
        assert back.payload_kg == run.payload_kg
    assert log.attachments["case1.toml"].decode().startswith("# embedded")
    assert log.metadata["versions"]["mcap"] and log.summary["case"] == "case1"
    assert len(log.channels["/analytic/dlcc/coefficients"].messages) == len(study.coefficients.t_s)


def test_the_study_read_back_from_its_log_is_the_study(tmp_path):
    """A study with its exact search, logged by `dlcc run`'s own function and read back: verification, exact
    search (evaluations, resolution, binding) and status are the study's, through to_dict / from_dict and
    the JSON of the log's summary; so are the runs, bit for bit."""
    import math

    from dlcc.app import open_run_log, study_with_log
    from dlcc.case import parse_case
    from dlcc.log.reader import study_from_log
    from dlcc.problem import build_problem

    text = _case_text(None)  # the log embeds the case, which replay rebuilds the model from
    p = build_problem(parse_case(tomllib.loads(text)), text)
    log = open_run_log(p, tmp_path / "run.mcap", log_step_s=0.0)  # every output sample
    study = study_with_log(p, log, exact=True)
    log.wait()
    back = study_from_log(read_log(tmp_path / "run.mcap"))
    assert back.status == study.status and back.exact is not None
    for mine, theirs in ((study.verification, back.verification), (study.exact, back.exact),
                         (study.verification_additional, back.verification_additional)):
        a, b = mine.to_dict(), theirs.to_dict()
        assert a.keys() == b.keys()
        for key in a:
            same = (a[key] == b[key] or (isinstance(a[key], float) and math.isnan(a[key]) and math.isnan(b[key])))
            assert same, key
    assert back.exact.evaluations == study.exact.evaluations and back.exact.payload_kg == study.exact.payload_kg
    assert set(back.runs) == set(study.runs)
    np.testing.assert_array_equal(back.runs["initial_load"].torque_nm, study.runs["initial_load"].torque_nm)
    assert back.coefficients.coefficient == study.coefficients.coefficient


def test_thinned_log_keeps_every_kth_sample(logged):
    _, study, paths = logged
    log = read_log(paths[1e-3])
    t = np.array(log.channels["/analytic/initial_load/joints"].log_time_ns) / 1e9
    np.testing.assert_allclose(t, study.runs["initial_load"].t_s[::2], atol=1e-9)


def test_schemas_are_valid_and_every_message_validates(logged):
    _, _, paths = logged
    log = read_log(paths[1e-3])
    for topic, ch in log.channels.items():
        jsonschema.Draft202012Validator.check_schema(ch.schema)
        validator = jsonschema.Draft202012Validator(ch.schema)
        for msg in ch.messages:
            errors = list(validator.iter_errors(msg))
            assert not errors, f"{topic}: {errors[0].message}"


def test_standard_reader_with_summary_and_crcs(logged):
    _, _, paths = logged
    with open(paths[0.0], "rb") as f:
        reader = make_reader(f, validate_crcs=True)
        summary = reader.get_summary()
        n = sum(1 for _ in reader.iter_messages())
    assert summary.statistics.message_count == n
    assert sum(len(c.messages) for c in read_log(paths[0.0]).channels.values()) == n


def test_figures_from_the_log_alone_and_resimulation(logged, tmp_path):
    _, _, paths = logged
    log = read_log(paths[1e-3])
    files = replot(log, tmp_path / "fig")
    assert {f.name for f in files} >= {"path.png", "deviation.png", "coefficients.png", "torque_joint1.png"}
    diffs = resimulate(log)
    assert set(diffs) == set(log.runs())
    for d in diffs.values():  # same machine, same versions: identical
        assert d["torque_nm"] == 0.0 and d["tip_m"] == 0.0 and d["samples_compared"] == d["samples_logged"]


def test_two_logs_are_compared_over_the_span_they_share_and_say_what_they_leave_out(logged, tmp_path):
    """The same study logged at every sample and every 4th: no difference, on the coarser log's samples; a run that
    ends early is compared up to its end with a note (it was compared up to B's end in silence, so a one-sample
    log agreed with any other), and logs of another case say so."""
    from dlcc.log.overlay import compare_run, overlay

    p, study, paths = logged
    full, thinned = read_log(paths[0.0]), read_log(paths[1e-3])
    both = overlay(full, thinned, tmp_path / "ov")
    assert both.notes == [] and set(both.runs) == set(study.runs) and both.figure.is_file()
    for label, d in both.runs.items():
        assert d.max_difference_m == 0.0 and d.samples == len(thinned.channels[
            f"/analytic/{label}/end_effector"].messages)
        assert d.peak_deviation_a_m == pytest.approx(study.runs[label].peak_deviation_m, rel=1e-12)
    t = np.linspace(0.0, 0.3, 301)
    dev = np.stack([np.sin(20 * t), 0 * t], axis=1)
    short = compare_run((t, dev), (t[:101], 2 * dev[:101]))  # B is twice A, up to t = 0.1 s
    assert (short.compared_from_s, short.compared_to_s, short.samples) == (0.0, pytest.approx(0.1), 101)
    assert short.max_difference_m == pytest.approx(np.abs(dev[:101, 0]).max())
    assert compare_run((t, dev), (t[:1], dev[:1])) is None  # one sample in common: nothing to compare
    broken = dev.copy()
    broken[5] = np.nan
    assert np.isnan(compare_run((t, broken), (t, dev)).deviation_nrmse)  # not 0.0, a perfect agreement
    other = tmp_path / "other.mcap"
    run = study.runs["initial_load"]
    half = dataclasses.replace(run, **{name: getattr(run, name)[:len(run.t_s) // 2] for name in SAMPLED_FIELDS})
    with RunLog(other, "analytic", "another_case", "# another\n" + _case_text(p), p.arm, log_settings(p)) as log:
        log.add_run("initial_load", half)  # as a diverged run would end
        log.close("completed")
    b_log = read_log(other)
    both = overlay(full, b_log, tmp_path / "ov2")
    end = b_log.channels["/analytic/initial_load/end_effector"].log_time_ns[-1] / 1e9  # logged every 2 ms
    assert end < float(half.t_s[-1]) + 1e-12 < 0.16
    assert both.notes[0] == "the logs are of different cases: A of 'case1', B of 'another_case'"
    assert both.notes[1].startswith(f"initial_load: compared over t = 0–{end:.4g} s only (A spans t = 0–0.3 s")
    assert set(both.runs) == {"initial_load"} and both.runs["initial_load"].compared_to_s == pytest.approx(end)


def test_replay_rebuilds_the_integrator_the_log_records():
    """A log names its method and tolerances; one written before the method was recorded ran DOPRI5 (a MuJoCo log
    of that time too: its ``integrator`` names MuJoCo's, its analytic torques came from DOPRI5); one whose "auto"
    chose DOP853 for the paper's law (before exprb43 was its method) replays DOP853; tolerances left to the method
    stay unset, so that a run that fell back from exprb43 to DOP853 does so again."""
    from dlcc.case import load_case, with_controller
    from dlcc.integrator import METHOD_LABELS
    from dlcc.log.reader import logged_integration
    from dlcc.problem import build_problem

    case = load_case("case1")[0]
    default = case.simulation
    assert (default.method, default.rtol, default.atol) == ("auto", None, None)
    tight = logged_integration(case, {"integrator": "Dormand-Prince 8(5,3) (DOP853), compiled", "method": "dop853",
                                      "rtol": "1e-07", "atol": "1e-09"})
    assert (tight.method, tight.rtol, tight.atol) == ("dop853", 1e-7, 1e-9)
    old = logged_integration(case, {"integrator": "Dormand-Prince 5(4), compiled, dense output",
                                    "rtol": "1e-07", "atol": "1e-09"})
    assert (old.method, old.rtol, old.atol) == ("dopri5", 1e-7, 1e-9)
    old_mujoco = logged_integration(case, {"integrator": "MuJoCo implicitfast", "rtol": "1e-07", "atol": "1e-09",
                                           "mujoco.timestep_s": "2.5e-05"})
    assert (old_mujoco.method, old_mujoco.rtol, old_mujoco.atol) == ("dopri5", 1e-7, 1e-9)
    before = logged_integration(case, {"method": "auto", "closed_loop_method": "dop853", "rtol": "1e-06",
                                       "atol": "1e-08"})
    assert (before.method, before.rtol, before.atol) == ("dop853", 1e-6, 1e-8)
    by_label = logged_integration(case, {"method": "auto", "integrator": METHOD_LABELS["dop853"], "rtol": "1e-06"})
    assert by_label.method == "dop853"
    now = logged_integration(case, {"method": "auto", "closed_loop_method": "exprb43", "paper_law_method": "exprb43",
                                    "rtol": "1e-05", "atol": "1e-07", "rtol_setting": "default",
                                    "atol_setting": "default"})
    assert (now.method, now.rtol, now.atol) == ("auto", None, None)
    set_by_case = logged_integration(case, {"method": "auto", "closed_loop_method": "exprb43",
                                            "paper_law_method": "exprb43", "rtol": "1e-06", "atol": "1e-07",
                                            "rtol_setting": "1e-06", "atol_setting": "default"})
    assert (set_by_case.method, set_by_case.rtol, set_by_case.atol) == ("auto", 1e-6, None)
    # the finite-element feed-forward's loop ran DOP853 until 2026-12-24 (exprb43 since), its paper's-law table
    # DOP853 before the paper's law ran exprb43: a log from before both replays DOP853 throughout; one that records
    # its table's exprb43 keeps "auto" (its runs on its own model are the table's, replayed exactly); the joint PD's
    # "auto" runs DOPRI5 on one element per link as it did, but exprb43 on a reduced mesh since 2026-12-24: an older
    # log of such a run replays DOPRI5
    ff_case, _ = with_controller(*load_case("case1"), "fe_feedforward_pd")
    assert logged_integration(ff_case, {"method": "auto", "closed_loop_method": "dop853", "rtol": "1e-06"}
                              ).method == "dop853"
    assert logged_integration(ff_case, {"method": "auto", "closed_loop_method": "dop853",
                                        "paper_law_method": "exprb43"}).method == "auto"
    assert logged_integration(ff_case, {"method": "auto", "closed_loop_method": "exprb43",
                                        "paper_law_method": "exprb43"}).method == "auto"
    assert logged_integration(ff_case, {"method": "auto", "closed_loop_method": "dop853",
                                        "paper_law_method": "dop853"}).method == "dop853"
    pd_case, _ = with_controller(*load_case("case1"), "joint_pd")
    assert logged_integration(pd_case, {"method": "auto", "closed_loop_method": "dopri5"}).method == "auto"
    reduced = build_problem(pd_case, n_elements=4, component_cutoff_hz=1000.0).arm
    assert logged_integration(pd_case, {"method": "auto", "closed_loop_method": "dopri5"}, arm=reduced).method == (
        "dopri5")
    assert logged_integration(pd_case, {"method": "auto", "closed_loop_method": "exprb43"}, arm=reduced).method == (
        "auto")
    odd = logged_integration(case, {"method": "dop853", "rtol": "inf", "atol": "-1"})
    assert (odd.rtol, odd.atol) == (default.rtol, default.atol)


def test_truncated_and_corrupted_logs_are_read_as_far_as_intact(logged, tmp_path):
    _, _, paths = logged
    data = paths[0.0].read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2])
    log = read_log(cut)
    assert log.error and "truncated" in log.error and log.status.startswith("unfinished")
    assert 0 < sum(len(c.messages) for c in log.channels.values())
    bad = bytearray(data)
    bad[len(data) // 3] ^= 0xFF
    broken = tmp_path / "bad.mcap"
    broken.write_bytes(bytes(bad))
    assert read_log(broken).error  # a CRC (chunk or data section) catches the flipped byte


def test_export_csv(logged, tmp_path):
    _, _, paths = logged
    files = export_csv(read_log(paths[1e-3]), tmp_path / "csv")
    ee = tmp_path / "csv" / "analytic__initial_load__end_effector.csv"
    assert ee in files
    header = ee.read_text().splitlines()[0].split(",")
    assert header[:3] == ["log_time_s", "desired_m.x", "desired_m.y"]
    log = read_log(paths[1e-3])
    scenes = scene_channels(log)  # the only channels not exported: every other one is a file
    assert scenes and all(t.endswith("/links") for t in scenes)
    assert len(files) == len(log.channels) - len(scenes)


def test_joint_states_carry_the_desired_angles_of_the_reference(logged, tmp_path):
    p, study, paths = logged
    log = read_log(paths[0.0])
    for label, run in study.runs.items():
        back = result_from_log(log, label, p)
        np.testing.assert_array_equal(back.desired_theta_rad, p.joint_ref[: len(run.t_s), 0])
    export_csv(log, tmp_path / "csv")
    header = (tmp_path / "csv" / "analytic__no_load__joints.csv").read_text().splitlines()[0].split(",")
    assert header[:5] == ["log_time_s", "theta_rad[0]", "theta_rad[1]", "theta_desired_rad[0]",
                          "theta_desired_rad[1]"]


def test_frame_transforms_place_the_world_frame_and_follow_the_base(logged):
    """Foxglove's 3D panel needs a transform naming the frame the SceneUpdate draws in (``world``)."""
    _, study, paths = logged
    log = read_log(paths[1e-3])
    for label, run in study.runs.items():
        tf = log.channels[f"/analytic/{label}/base_frame"]
        scene = log.channels[f"/analytic/{label}/links"]
        assert tf.schema_name == "foxglove.FrameTransform"
        assert tf.log_time_ns == scene.log_time_ns  # one transform per drawing
        assert {e["frame_id"] for m in scene.messages for e in m["entities"]} == {"world"}
        assert {m["parent_frame_id"] for m in tf.messages} == {"world"}
        assert {m["child_frame_id"] for m in tf.messages} == {f"analytic/{label}/base"}
        t = np.array(tf.log_time_ns) / 1e9
        rows = np.searchsorted(run.t_s, t - 1e-12)
        xy = np.array([[m["translation"]["x"], m["translation"]["y"]] for m in tf.messages])
        np.testing.assert_array_equal(xy, run.q[rows, :2])
        sec = np.array([m["timestamp"]["sec"] + m["timestamp"]["nsec"] * 1e-9 for m in tf.messages])
        np.testing.assert_allclose(sec, t, atol=1e-9)


def test_parquet_export_holds_the_csv_tables_with_typed_columns(logged, tmp_path):
    import pyarrow.parquet as pq

    _, _, paths = logged
    log = read_log(paths[1e-3])
    files = export_parquet(log, tmp_path / "pq")
    assert len(files) == len(log.channels) - len(scene_channels(log))
    joints = pq.read_table(tmp_path / "pq" / "analytic__initial_load__joints.parquet")
    columns, rows = channel_table(log.channels["/analytic/initial_load/joints"])
    assert joints.column_names == columns and joints.num_rows == len(rows)
    assert all(str(t) == "double" for t in joints.schema.types)
    np.testing.assert_array_equal(joints.column("torque_nm[1]").to_numpy(), [r["torque_nm[1]"] for r in rows])
    coeffs = pq.read_table(tmp_path / "pq" / "analytic__dlcc__coefficients.parquet")
    assert coeffs.schema.metadata[b"topic"] == b"/analytic/dlcc/coefficients"
    acc = coeffs.column("accuracy").to_pylist()  # an unbounded coefficient (JSON null) is a missing value
    logged_acc = [m["accuracy"] for m in log.channels["/analytic/dlcc/coefficients"].messages]
    assert [v is None for v in acc] == [v is None for v in logged_acc]
    assert [v for v in acc if v is not None] == [v for v in logged_acc if v is not None]


def test_coefficients_of_plus_and_minus_infinity_keep_their_sign_in_the_log_its_tables_and_figures(logged,
                                                                                                   tmp_path):
    """+∞ (no limit) is JSON null, −∞ (the initial load already beyond a bound, dlcc.coefficients) the string "-inf":
    both read back, validate against the schema, export as numbers and are drawn."""
    import dataclasses
    import math

    import pyarrow.parquet as pq

    from dlcc.log.reader import coefficients_from_log
    from dlcc.plots import plot_study

    p, study, _ = logged
    c = study.coefficients
    acc, tor = c.accuracy.copy(), c.torque.copy()
    acc[:3], acc[3:6], tor[4, 1] = np.inf, -np.inf, -np.inf
    comb = np.minimum(acc, tor.min(axis=1))
    c = dataclasses.replace(c, accuracy=acc, torque=tor, combined=comb, coefficient=-np.inf,
                            accuracy_unbounded=True)
    path = tmp_path / "run.mcap"
    summary = result_dict(dataclasses.replace(study, coefficients=c))
    assert summary["load_coefficient"] == "-inf"  # plain JSON; its summary reads it (it compared a string once)
    assert re.search(r"load coefficient C +-inf\n", summary_table(summary))
    with RunLog(path, "analytic", p.name, _case_text(p), p.arm, log_settings(p), log_step_s=0.0) as log:
        log.add_coefficients(c)
        log.close("completed", summary=summary)
    log = read_log(path)
    back = coefficients_from_log(log)
    np.testing.assert_array_equal(back.accuracy, acc)
    np.testing.assert_array_equal(back.torque, tor)
    np.testing.assert_array_equal(back.combined, comb)
    assert back.coefficient == -np.inf
    ch = log.channels["/analytic/dlcc/coefficients"]
    assert ch.messages[0]["accuracy"] is None and ch.messages[3]["accuracy"] == "-inf"
    validator = jsonschema.Draft202012Validator(ch.schema)
    assert all(not list(validator.iter_errors(m)) for m in ch.messages)
    export_parquet(log, tmp_path / "pq")
    table = pq.read_table(tmp_path / "pq" / "analytic__dlcc__coefficients.parquet")
    assert str(table.schema.field("accuracy").type) == "double"
    assert table.column("accuracy").to_pylist()[2:4] == [None, -math.inf]
    assert table.column("torque[1]").to_pylist()[4] == -math.inf
    figures = plot_study(dataclasses.replace(study, coefficients=c), tmp_path / "fig", workers=1)
    assert (tmp_path / "fig" / "coefficients.png") in figures


@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="needs Linux's /dev/full (every write: no space left)")
def test_a_log_that_cannot_be_written_says_which_and_why(logged):
    from dlcc.errors import OutputError

    p, study, _ = logged
    log = RunLog(Path("/dev/full"), "analytic", p.name, _case_text(p), p.arm, log_settings(p), log_step_s=0.0)
    log.add_run("initial_load", study.runs["initial_load"])
    with pytest.raises(OutputError, match=r"writing the run log /dev/full failed: .*No space left on device"):
        log.close("completed")


def test_figures_that_cannot_be_written_say_where_and_why(logged, tmp_path):
    from dlcc.errors import OutputError
    from dlcc.plots import plot_study

    _, study, _ = logged
    (tmp_path / "a_file").write_text("")
    with pytest.raises(OutputError, match="writing the figures into .*a_file/figures failed: .*Not a directory"):
        plot_study(study, tmp_path / "a_file" / "figures")
    for workers in (1, 2):  # a figure's file that is a folder: drawn here, and in the worker processes
        (tmp_path / str(workers) / "path.png").mkdir(parents=True)
        with pytest.raises(OutputError, match=f"figures into .*{workers} failed: .*Is a directory: .*path.png"):
            plot_study(study, tmp_path / str(workers), workers=workers)


def test_a_log_whose_embedded_case_is_not_toml_is_named(logged, tmp_path):
    import dataclasses

    from dlcc.errors import DlccError
    from dlcc.log.reader import problem_from_log

    log = read_log(logged[2][1e-3])
    damaged = dataclasses.replace(log, metadata={**log.metadata, "case": {"toml": "[links\nlength_m = "}})
    with pytest.raises(DlccError, match="the case embedded in the log .* is not valid TOML"):
        problem_from_log(damaged)
    with pytest.raises(DlccError, match="is a folder, not a log"):
        read_log(tmp_path)


def _dlcc(*args):
    return subprocess.run([sys.executable, "-m", "dlcc.cli", *map(str, args)], capture_output=True, text=True,
                          timeout=600)


@pytest.mark.slow
def test_cli_failed_run_still_leaves_a_finished_log(tmp_path):
    from dlcc.case import resolve_case_path

    text = resolve_case_path("case1").read_text().replace("duration_s = 2.0", "duration_s = 0.3")
    text = text.replace("[control]", "[simulation]\ndivergence_deflection_fraction = 1e-5\n\n[control]")
    case = tmp_path / "diverges.toml"
    case.write_text(text)
    proc = _dlcc("run", case, "--out", tmp_path / "o", "--no-plots")
    assert proc.returncode == 2 and "diverged" in proc.stderr and "Traceback" not in proc.stderr
    log = read_log(tmp_path / "o" / "run.mcap")
    assert log.error is None and log.status == "failed"
    assert "diverged" in log.metadata["status"]["message"]
    assert "no_load" in log.runs() and log.metadata["run/no_load"]["status"] == "diverged"
    proc = _dlcc("replay", tmp_path / "o" / "run.mcap", "--out", tmp_path / "r")
    assert proc.returncode == 0 and "status: failed" in proc.stdout


def test_drawn_links_of_a_reduced_arm_are_those_of_its_full_mesh():
    """The log draws a reduced link through its basis: the same points as the full mesh at the mapped state."""
    from dlcc.case import load_case
    from dlcc.log.writer import link_points_batch
    from dlcc.problem import build_problem
    from fem_model.shapes import link_points

    case, text = load_case("case1")
    full = build_problem(case, text, n_elements=8).arm
    red = build_problem(case, text, n_elements=8, component_cutoff_hz=1000.0).arm
    rng = np.random.default_rng(1)
    q = 1e-3 * rng.normal(size=(3, red.n_q))
    q[:, red.theta_index] = [0.3, -0.8]
    x = np.linspace(0.0, 1.0, 7)
    for k in range(3):
        q_full = np.zeros(full.n_q)
        q_full[:2] = q[k, :2]
        for i in range(red.n_links):
            q_full[full.theta_index[i]] = q[k, red.theta_index[i]]
            q_full[full.link_flex_slice(i)] = red.nodal_flexural(i, q[k, red.link_flex_slice(i)])
        for pts_red, pts_full in zip(link_points_batch(red, q[k:k + 1], x), link_points(full, q_full, x),
                                     strict=True):
            np.testing.assert_allclose(pts_red[0], pts_full, atol=1e-13)


def test_a_log_closed_in_its_block_keeps_that_status_and_finishes_in_the_background(tmp_path):
    """``close(wait=False)`` inside ``with RunLog``: leaving the block does not rewrite the status; an error after
    the close propagates and leaves the completed log as it was."""
    from dlcc.log.writer import LogStatus

    p = reduced_problem("case1", duration_s=0.05)
    path = tmp_path / "run.mcap"
    with pytest.raises(RuntimeError, match="after the study"):
        with RunLog(path, "analytic", p.name, _case_text(p), p.arm, {}) as log:
            log.close(LogStatus.COMPLETED, summary={"done": True}, wait=False)
            raise RuntimeError("after the study")
    log.wait()
    back = read_log(path)
    assert back.error is None and back.status == "completed" and back.summary == {"done": True}


def test_batched_link_points_match_the_shapes_module():
    """The log's vectorized deformed-link points equal fem_model.shapes.link_points state by state."""
    from dlcc.log.writer import link_points_batch
    from fem_model.shapes import link_points
    from tests.cases import reduced_problem

    arm = reduced_problem("case1", 0.1).arm_with_payload(0.5)
    rng = np.random.default_rng(1)
    q = rng.normal(scale=0.05, size=(7, arm.n_q))
    x = np.linspace(0.0, 1.0, 11)
    batch = link_points_batch(arm, q, x)
    for k in range(len(q)):
        for i, pts in enumerate(link_points(arm, q[k], x)):
            np.testing.assert_allclose(batch[i][k], pts, rtol=0, atol=1e-14)


def test_cli_export_writes_both_formats_and_asks_for_one(logged, tmp_path):
    _, _, paths = logged
    proc = _dlcc("export", paths[1e-3], "--csv", tmp_path / "c", "--parquet", tmp_path / "p")
    assert proc.returncode == 0, proc.stderr
    n = len(read_log(paths[1e-3]).channels) - len(scene_channels(read_log(paths[1e-3])))
    assert f"wrote {n} CSV files" in proc.stdout and f"wrote {n} Parquet files" in proc.stdout
    assert len(list((tmp_path / "p").glob("*.parquet"))) == n
    proc = _dlcc("export", paths[1e-3])
    assert proc.returncode == 2
    assert proc.stderr.strip() == "dlcc: error: export needs --csv DIR and/or --parquet DIR"
