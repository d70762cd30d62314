"""Design sweeps: specs, field paths, serial = processes = Dask, resume, failing designs."""

from __future__ import annotations

import copy

import pytest

from dlcc.errors import CaseFileError
from dlcc.sweep import designs, parse_values, parse_vary, read_table, run_sweep, set_field
from tests.cases import case_dict


@pytest.fixture(scope="module")
def base():
    data = copy.deepcopy(case_dict("case1"))
    data["path"]["duration_s"] = 0.3
    return data


FIELDS = [("links.*.area_moment_m4", [3e-8, 5.5e-8]), ("links.1.motor.stall_torque_nm", [60.0, 160.0])]


def _values(rows):
    keys = ("status", "dlcc_kg", "exact_dlcc_kg", "binding_constraint", "peak_deviation_m")
    return sorted(tuple(str(r[k]) for k in (f for f, _ in FIELDS)) + tuple(str(r[k]) for k in keys) for r in rows)


def test_specs_and_field_paths():
    assert parse_values("1,2.5,up") == [1, 2.5, "up"]
    assert parse_values("lin:0:1:3") == [0.0, 0.5, 1.0]
    assert parse_values("lin:1.2:1.35:3") == [1.2, 1.275, 1.35]  # no float noise (1.2750000000000001) in sweep.csv
    assert parse_values("log:1e-8:1e-6:3") == pytest.approx([1e-8, 1e-7, 1e-6])
    assert parse_vary("path.duration_s=1,2") == ("path.duration_s", [1, 2])
    with pytest.raises(CaseFileError, match="FIELD=SPEC"):
        parse_vary("path.duration_s")
    with pytest.raises(CaseFileError, match="positive ends"):
        parse_values("log:0:1:3")
    with pytest.raises(CaseFileError, match="has an empty item"):  # the empty item was dropped in silence
        parse_values("1,,2")
    data = case_dict("case1")
    set_field(data, "links.*.motor.stall_torque_nm", 99.0)
    assert [lk["motor"]["stall_torque_nm"] for lk in data["links"]] == [99.0, 99.0]
    set_field(data, "links.0.damping_ratio", 0.02)  # an optional field absent from the file
    assert data["links"][0]["damping_ratio"] == 0.02
    with pytest.raises(CaseFileError, match="list of 2"):
        set_field(data, "links.2.length_m", 1.0)
    with pytest.raises(CaseFileError, match="no 'pth'"):
        set_field(data, "pth.duration_s", 1.0)
    assert len(designs(FIELDS)) == 4 and len(designs(FIELDS, samples=3, seed=1)) == 3


@pytest.mark.slow
def test_serial_processes_and_dask_give_the_same_rows(base, tmp_path):
    serial = run_sweep(base, FIELDS, tmp_path / "s.csv", workers=1)
    procs = run_sweep(base, FIELDS, tmp_path / "p.csv", workers=2)
    assert serial.computed == 4 and serial.failed == 0
    assert _values(serial.rows) == _values(procs.rows)
    from distributed import Client, LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, \
            Client(cluster) as client:
        dask = run_sweep(base, FIELDS, tmp_path / "d.csv", client=client)
    assert _values(dask.rows) == _values(serial.rows)
    on_disk = read_table(tmp_path / "d.csv")
    assert _values(on_disk) == _values(serial.rows)


def test_resume_completes_an_interrupted_table_without_recomputing(base, tmp_path):
    table = tmp_path / "t.csv"
    seen = []

    def interrupt(row):
        seen.append(row)
        if len(seen) == 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_sweep(base, FIELDS, table, workers=1, progress=interrupt)
    kept = read_table(table)
    assert len(kept) == 2
    assert kept == seen  # read back with the types they were computed with (floats to the bit, enums, None)
    with open(table, "a") as f:  # a torn last line, as a kill mid-write would leave
        f.write("3e-08,60.0,o")
    res = run_sweep(base, FIELDS, table, workers=1, resume=True)
    assert res.computed == 2 and res.skipped == 2 and len(read_table(table)) == 4
    assert _values(read_table(table)[:2]) == _values(kept)
    assert res.rows[:2] == kept and all(isinstance(r["dlcc_kg"], float) for r in res.rows)


def test_resume_refuses_a_table_of_another_case_controller_or_search(base, tmp_path):
    """Rows are keyed by the varied fields' values alone: resumed under another case (a motor, the controller) or
    without the exact search, the table's rows would be the other sweep's results under this one's name."""
    from dlcc.controllers import default_spec
    from dlcc.sweep_identity import identity_path

    fields = [("links.1.motor.stall_torque_nm", [160.0])]
    table = tmp_path / "t.csv"
    run_sweep(base, fields, table, workers=1, exact=False)
    other_motor = copy.deepcopy(base)
    other_motor["links"][0]["motor"]["stall_torque_nm"] = 120.0
    other_law = {**copy.deepcopy(base), "control": default_spec("joint_pd").model_dump(exclude_none=True)}
    for data, exact, named in (
            (other_motor, False, r"links\.0\.motor\.stall_torque_nm = 120\.0 now, 160\.0 in its rows"),
            (other_law, False, r"control\.type = 'joint_pd' now, 'feedback_linearization'"),
            (base, True, r"exact_search = True now, False in its rows")):
        with pytest.raises(CaseFileError, match=named):
            run_sweep(data, fields, table, workers=1, exact=exact, resume=True)
    renamed = {**copy.deepcopy(base), "name": "another_name"}  # a case's name changes no result
    assert run_sweep(renamed, fields, table, workers=1, exact=False, resume=True).skipped == 1
    varied_base = copy.deepcopy(base)  # nor does the base value of a varied field, which every design sets
    varied_base["links"][1]["motor"]["stall_torque_nm"] = 99.0
    assert run_sweep(varied_base, fields, table, workers=1, exact=False, resume=True).skipped == 1
    identity_path(table).unlink()  # a table without its record (or of a version before it): refused, not guessed
    with pytest.raises(CaseFileError, match="t.csv.json beside it, the record of the case and settings"):
        run_sweep(base, fields, table, workers=1, exact=False, resume=True)


def test_fields_given_twice_or_overlapping_are_refused():
    """`--vary links.0.length_m=1,2 --vary links.0.length_m=3` would run length 3 twice under the rows 1 and 2."""
    for a, b in (("links.0.length_m", "links.0.length_m"), ("links.*.length_m", "links.0.length_m"),
                 ("path.end_effector", "path.end_effector.x.coefficients.0"),
                 ("links.01.length_m", "links.1.length_m")):
        with pytest.raises(CaseFileError, match="give each case field once"):
            designs([(a, [1.0, 2.0]), (b, [3.0])])
    assert len(designs([("links.0.length_m", [1.0]), ("links.1.length_m", [2.0, 3.0])])) == 2


def test_failing_designs_are_rows_not_crashes(base, tmp_path):
    fields = [("links.0.length_m", [-1.0, 1.2]), ("path.end_effector.x.coefficients.0", [1.84, 3.0])]
    res = run_sweep(base, fields, tmp_path / "f.csv", workers=1, exact=False)
    by = {(r["links.0.length_m"], r["path.end_effector.x.coefficients.0"]): r for r in res.rows}
    assert by[(-1.0, 1.84)]["status"] == "failed" and "links[0].length_m" in by[(-1.0, 1.84)]["message"]
    assert by[(1.2, 3.0)]["status"] == "failed" and "out of reach" in by[(1.2, 3.0)]["message"]
    assert by[(1.2, 1.84)]["status"] == "ok"


def test_sweeps_sharing_known_rows_evaluate_a_common_design_once(base, tmp_path, monkeypatch):
    """The report's sensitivity sweeps each hold the case's own design: with one ``known_rows`` it is evaluated by
    the first sweep only, and the second's row for it is the first's results under its own field values. A field
    set to its default is the same design; the exact search's setting is part of what a row is."""
    import dlcc.sweep as sw

    evaluated: list[dict] = []
    execute = sw.execute_designs
    monkeypatch.setattr(sw, "execute_designs",
                        lambda b, pending, *a: evaluated.extend(pending) or execute(b, pending, *a))
    known: dict = {}
    first = run_sweep(base, [("links.*.damping_ratio", [0.0, 0.05])], tmp_path / "a.csv", workers=1, exact=False,
                      known_rows=known)
    second = run_sweep(base, [("path.elbow", ["up", "down"])], tmp_path / "b.csv", workers=1, exact=False,
                       known_rows=known)
    assert evaluated == [{"links.*.damping_ratio": 0.0}, {"links.*.damping_ratio": 0.05}, {"path.elbow": "down"}]
    assert (first.computed, second.computed, second.skipped) == (2, 1, 1)
    nominal = next(r for r in first.rows if r["links.*.damping_ratio"] == 0.0)
    shared = next(r for r in read_table(tmp_path / "b.csv") if r["path.elbow"] == "up")
    assert shared["dlcc_kg"] == nominal["dlcc_kg"] and shared["status"] == nominal["status"]
    assert float(shared["dlcc_kg"]) != float(next(r for r in second.rows if r["path.elbow"] == "down")["dlcc_kg"])
    evaluated.clear()
    run_sweep(base, [("path.elbow", ["up"])], tmp_path / "c.csv", workers=1, exact=True, known_rows=known)
    assert evaluated == [{"path.elbow": "up"}]


def test_a_two_field_sweep_draws_each_field_and_the_heat_map(base, tmp_path, monkeypatch):
    """plot_sweep draws the DLCC against each varied field and, with two fields, the heat map (its colorbar laid out
    with the axes, a text field such as path.elbow as categories): one cell per design holding that design's exact
    DLCC, 0 kg where the arm is infeasible without load, titled by what it shows (the paper method's C m_e without
    the exact search, blank where the arm is infeasible without load: eq. 19's value there is negative, not a
    capacity, as the run summaries say)."""
    import matplotlib.pyplot as plt
    import numpy as np

    import dlcc.plots as plots
    from dlcc.sweep import plot_sweep

    drawn: dict[str, tuple[str, np.ndarray | None, list[str], dict[str, np.ndarray]]] = {}
    save = plots.save_figure

    def keep(fig, path):
        ax = fig.axes[0]
        cells = np.asarray(ax.images[0].get_array()) if ax.images else None
        drawn[path.name] = (ax.get_title(), cells, ax.get_legend_handles_labels()[1],
                            {line.get_label(): np.asarray(line.get_ydata(), float) for line in ax.lines})
        return save(fig, path)

    monkeypatch.setattr(plots, "save_figure", keep)
    fields = [("links.0.motor.stall_torque_nm", [5.0, 160.0]), ("path.elbow", ["up", "down"])]
    res = run_sweep(base, fields, tmp_path / "s.csv", workers=1)
    (tmp_path / "figures").mkdir()
    files = plot_sweep(res, tmp_path / "figures")
    assert [f.name for f in files] == ["dlcc_vs_links_0_motor_stall_torque_nm.png", "dlcc_vs_path_elbow.png",
                                       "heatmap.png"]
    assert all(f.stat().st_size > 10_000 for f in files)
    exact = {(r["links.0.motor.stall_torque_nm"], r["path.elbow"]): r["exact_dlcc_kg"] for r in res.rows}
    assert exact[(5.0, "up")] == exact[(5.0, "down")] == 0.0 and exact[(160.0, "up")] > 0.5  # 5 N·m: no load fails
    title, cells, _, _ = drawn["heatmap.png"]
    assert title == "exact DLCC"
    np.testing.assert_array_equal(cells, [[exact[(5.0, "up")], exact[(160.0, "up")]],
                                          [exact[(5.0, "down")], exact[(160.0, "down")]]])
    assert "exact DLCC" in drawn["dlcc_vs_path_elbow.png"][2]
    plt.close("all")
    paper = run_sweep(base, fields, tmp_path / "paper.csv", workers=1, exact=False)
    plot_sweep(paper, tmp_path / "figures")
    title, cells, _, _ = drawn["heatmap.png"]
    assert title == "paper-method DLCC, C m_e (blank: infeasible without load)"
    c_me = {(r["links.0.motor.stall_torque_nm"], r["path.elbow"]): float(r["dlcc_kg"]) for r in paper.rows}
    assert c_me[(5.0, "up")] < 0.0 and c_me[(160.0, "up")] > 0.0  # eq. 19's value where no load fails: negative
    np.testing.assert_array_equal(cells, [[np.nan, c_me[(160.0, "up")]], [np.nan, c_me[(160.0, "down")]]])
    lines = drawn["dlcc_vs_path_elbow.png"][3]
    paper_points = np.concatenate([lines["paper method, C m_e"], lines["paper method, (1 + C) m_e"]])
    assert np.nanmin(paper_points) > 0.0 and np.isnan(paper_points).sum() == 4  # two figures of the two such designs
    np.testing.assert_array_equal(lines["infeasible without load (no capacity)"], [0.0, 0.0])  # marked at 0 kg
    assert "exact DLCC" not in drawn["dlcc_vs_path_elbow.png"][2]  # no empty legend entry without the search
