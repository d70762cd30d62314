"""The dlcc command as a user runs it."""

from __future__ import annotations

import json
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

from dlcc.case import resolve_case_path


def _write_short_case(tmp_path, duration_s=0.4):
    """case1 with a short path, written as TOML by hand (no extra dependency)."""
    src = resolve_case_path("case1").read_text()
    src = src.replace("duration_s = 2.0", f"duration_s = {duration_s}")
    assert tomllib.loads(src)["path"]["duration_s"] == duration_s
    f = tmp_path / "short.toml"
    f.write_text(src)
    return f


def _dlcc(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "dlcc.cli", *map(str, args)], capture_output=True,
                          text=True, cwd=cwd, timeout=600)


@pytest.mark.slow
def test_run_writes_result_json_and_figures(tmp_path):
    case = _write_short_case(tmp_path)
    out = tmp_path / "out"
    proc = _dlcc("run", case, "--out", out)
    assert proc.returncode == 0, proc.stderr  # exit 1 would be a study that is not "ok"
    res = json.loads((out / "result.json").read_text())
    assert res["status"] == "ok"
    for key in ("case", "dlcc_kg", "dlcc_total_kg", "dlcc_additional_kg", "load_coefficient", "binding",
                "exact_dlcc_kg", "verification", "timing_s"):
        assert key in res
    assert res["binding"]["constraint"] in ("torque", "accuracy")
    assert res["dlcc_additional_kg"] == res["dlcc_kg"] + res["initial_payload_kg"]
    assert {"payload_kg", "peak_deviation_m", "peak_torque_usage", "feasible"} <= set(res["verification"])
    for fig in ("path", "deviation", "flexural", "coefficients", "torque_joint1", "torque_joint2"):
        assert (out / f"{fig}.png").stat().st_size > 10_000
    assert "exact DLCC" in proc.stdout


def test_a_run_into_a_folder_of_an_earlier_run_names_the_files_it_did_not_write(tmp_path, capsys):
    """A case-3 result beside a case-1 log and figures looked like one run's output."""
    from dlcc.cli import main

    out = tmp_path / "out"
    out.mkdir()
    for name in ("run.mcap", "path.png", "result.json", "notes.txt"):
        (out / name).write_text("from before")
    assert main(["run", str(_write_short_case(tmp_path, 0.2)), "--no-exact", "--no-plots", "--no-log",
                 "--out", str(out)]) in (0, 1)
    err = capsys.readouterr().err
    assert f"note: {out} also holds path.png, run.mcap, which this run did not write" in err  # not result.json
    assert "notes.txt" not in err  # not a kind of file the commands write


def test_modes_json():
    proc = _dlcc("modes", "case1", "--json")
    res = json.loads(proc.stdout)
    assert len(res["locked_joints_hz"]) == 4
    lk = res["links_clamped_free"][0]
    assert abs(lk["fe_hz"][0] / lk["euler_bernoulli_hz"][0] - 1) < 0.005


def test_bad_case_is_one_message_without_traceback(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(_write_short_case(tmp_path).read_text().replace("length_m = 1.2", "length_m = -1.2", 1))
    proc = _dlcc("run", bad, "--out", tmp_path / "o")
    assert proc.returncode == 2
    assert "links[0].length_m" in proc.stderr and "Traceback" not in proc.stderr


def test_a_command_that_fails_before_writing_leaves_no_empty_output_folder(tmp_path, capsys):
    from dlcc.cli import main

    kept = tmp_path / "existing"
    kept.mkdir()
    for out in (tmp_path / "new" / "out", kept):
        assert main(["run", "case1", "--log-step", "-1", "--no-plots", "--out", str(out)]) == 2
        assert "log-step" in capsys.readouterr().err
    assert not (tmp_path / "new").exists() and kept.is_dir()  # the folder it made is gone, the user's kept


@pytest.mark.parametrize(("args", "says"), [
    (["sweep", "case1", "--vary", "links.0.length_m=1.1,1.2", "--samples", "-1"], "--samples: must be at least 1"),
    (["sweep", "case1", "--vary", "links.0.length_m=1.1,1.2", "--seed", "x"], "--seed: must be a whole number"),
    (["sweep", "case1", "--vary", "links.0.length_m=1.1,1.2", "--workers", "0"], "--workers: must be at least 1"),
    (["sweep", "case1", "--vary", "links.0.length_m=1.1,1.2", "--scheduler", "notanaddress"],
     "--scheduler notanaddress: cannot reach a Dask scheduler there"),
    (["run", "case1", "--log-step", "inf"], "--log-step must be 0 or a positive time"),
    (["run", "case1", "--no-log", "--log-search"], "--log-search shapes the run log, which --no-log leaves out"),
    # these ran: a log of one sample per run, a report blamed on a case file, a sweep whose rows named values that
    # were not run, and two cases written to one file
    (["run", "case1", "--log-step", "5"], "--log-step 5 s would log at most two samples of the path"),
    (["report", "--duration", "-1"], "--duration: must be a positive time in seconds, got -1"),
    (["sweep", "case1", "--vary", "links.0.length_m=1.1", "--vary", "links.*.length_m=1.2"],
     "--vary 'links.0.length_m' and --vary 'links.*.length_m' overlap"),
    (["mjcf", "case1", str(Path(__file__).parents[1] / "models" / "case1.toml")], "are both named 'case1'"),
])
def test_bad_option_values_are_one_message(args, says, tmp_path, capsys):
    """Each of these was a traceback (a ValueError from numpy or distributed, or an OverflowError in the log)."""
    from dlcc.cli import main

    try:
        code = main([*args, "--out", str(tmp_path / "out")])
    except SystemExit as stop:  # argparse's own errors
        code = stop.code
    err = capsys.readouterr().err
    assert code == 2 and says in err and "Traceback" not in err


def test_a_bug_exits_with_its_own_status_and_its_traceback():
    """A script must tell a crash from an infeasible case (exit 1): a bug is 3, with the traceback shown."""
    script = ("import sys, dlcc.cli as cli\n"
              "cli.COMMANDS['modes'] = lambda args: 1 / 0\n"
              "sys.argv = ['dlcc', 'modes', 'case1']\n"
              "cli.console_main()\n")
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 3
    assert "ZeroDivisionError" in proc.stderr and "dlcc: internal error" in proc.stderr


def test_version_and_the_one_time_compilation_notice(capsys, monkeypatch):
    import pytest

    import fem_model.kernel_cache as kc
    from dlcc import __version__
    from dlcc.cli import main
    with pytest.raises(SystemExit) as err:
        main(["--version"])
    assert err.value.code == 0 and capsys.readouterr().out.strip() == f"dlcc {__version__}"
    monkeypatch.setattr(kc, "is_compiled", lambda dispatcher: True)  # a warm cache: no notice
    monkeypatch.setattr("dlcc.cli._COMPILATION_ANNOUNCED", [])
    assert main(["controllers", "--json"]) == 0
    assert "compiling" not in capsys.readouterr().err
    from dlcc import cli
    from dlcc.integrator import dopri5
    from dlcc.rate_kinds import RATE_LINEARIZED, RATE_MEASURED

    monkeypatch.setattr(cli, "_COMPILATION_ANNOUNCED", [])  # not given yet in this process
    monkeypatch.setattr(kc, "is_compiled", lambda dispatcher: False)  # as on a fresh install
    assert main(["controllers", "--json"]) == 0
    assert capsys.readouterr().err.count("compiling the numerical kernels (first run only") == 1  # once
    # joint_pd runs DOPRI5 on the measured-state right-hand side: its kernel, not DOPRI5's for the paper's law
    for compiled, notice in ((RATE_LINEARIZED, True), (RATE_MEASURED, False)):
        monkeypatch.setattr(cli, "_COMPILATION_ANNOUNCED", [])
        monkeypatch.setattr(kc, "is_compiled", lambda dispatcher, k=compiled: dispatcher is dopri5.kernel(k))
        cli._load_case("case1", "joint_pd")
        assert ("compiling the numerical kernels" in capsys.readouterr().err) == notice


def _run_case1_in_a_fresh_process(prelude: str, printed: str) -> str:
    """One run of case 1 at m_e in a new interpreter after ``prelude``; the value of ``printed`` after it."""
    code = (f"import sys\n{prelude}\n"
            "from dlcc.case import load_case\nfrom dlcc.problem import build_problem\n"
            "from dlcc.simulation import simulate\n"
            "case, text = load_case('case1')\n"
            "run = simulate(build_problem(case, text), case.dlcc.initial_payload_kg)\n"
            "assert run.completed and run.n_rhs > 0, run.status\n"
            f"print({printed})\n")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    return done.stdout.split("\n")[-2]


def test_a_run_of_the_case_file_never_imports_scipy_linalg():
    # fem_model.cython_linalg: importing scipy.linalg takes about 0.2 s, 7 % of a whole `dlcc run`; the run needs
    # only its Cython BLAS and LAPACK (numba's np.linalg and dlcc.lapack), loaded on their own
    assert _run_case1_in_a_fresh_process("", "sorted(m for m in sys.modules if m.startswith('scipy.linalg'))") == (
        "['scipy.linalg.cython_blas', 'scipy.linalg.cython_lapack']")


def test_where_scipys_modules_are_not_found_a_run_imports_scipy_linalg_as_before():
    prelude = ("import importlib.machinery as m\n"
               "find = m.PathFinder.find_spec\n"
               "m.PathFinder.find_spec = classmethod(lambda cls, name, path=None, target=None: None if name.startswith("
               "'scipy.linalg.cython_') else find(name, path, target))\n"
               "from fem_model.cython_linalg import preload\n"
               "assert preload() == ()\n"
               "m.PathFinder.find_spec = find")
    assert _run_case1_in_a_fresh_process(prelude, "'scipy.linalg' in sys.modules") == "True"


def test_scipy_linalg_imported_after_the_preload_is_whole():
    import scipy.linalg
    import scipy.linalg.cython_lapack

    from fem_model.cython_linalg import preload

    preload()  # binds the preloaded modules to the package, as an import would have
    assert scipy.linalg.cython_lapack is sys.modules["scipy.linalg.cython_lapack"]
    assert "dgeev" in scipy.linalg.cython_lapack.__pyx_capi__
    a = np.array([[2.0, 1.0], [1.0, 3.0]])
    np.testing.assert_allclose(scipy.linalg.solve(a, a), np.eye(2), atol=1e-15)


def test_input_and_output_problems_are_one_message_before_any_run(tmp_path, capsys, monkeypatch):
    """An output folder that is a file, a misspelt sweep field, a log that is not MCAP: exit 2, one line, no output."""
    from dlcc.cli import main

    taken = tmp_path / "taken"
    taken.write_text("")
    assert main(["run", "case1", "--no-exact", "--out", str(taken)]) == 2
    assert "is a file, not a folder" in capsys.readouterr().err
    out = tmp_path / "sweep"
    assert main(["sweep", "case1", "--vary", "links.*.lenght_m=1,1.2", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "links[0].lenght_m: Extra inputs are not permitted" in err and not (out / "sweep.csv").exists()
    assert main(["replay", str(resolve_case_path("case1"))]) == 2
    captured = capsys.readouterr()
    assert captured.out == "" and captured.err.count("\n") == 1 and "is not an MCAP log" in captured.err
    monkeypatch.chdir(tmp_path)  # mjcf writes under out/ by default, never into the installed package
    assert main(["mjcf", "case3"]) == 0
    assert (tmp_path / "out" / "mjcf" / "case3.xml").is_file()


def test_an_interrupt_wrapped_by_the_kernel_dispatcher_is_still_an_interrupt(monkeypatch, capsys):
    """Ctrl-C landing while numba enters a kernel surfaces as SystemError with the interrupt as its context."""
    import dlcc.cli as cli

    def interrupted_inside_a_kernel(args):
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt:
            raise SystemError("CPUDispatcher(<function integrate>) returned a result with an exception set")  # noqa: B904

    def other_system_error(args):
        raise SystemError("not an interrupt")

    monkeypatch.setitem(cli.COMMANDS, "modes", interrupted_inside_a_kernel)
    assert cli.main(["modes"]) == 130
    assert capsys.readouterr().err.strip().endswith("dlcc: interrupted")
    monkeypatch.setitem(cli.COMMANDS, "modes", other_system_error)
    with pytest.raises(SystemError, match="not an interrupt"):
        cli.main(["modes"])


def test_the_path_figure_draws_the_simulated_arm():
    """path.png draws the arm like the paper's figs. 4 and 11: each snapshot's last link ends on the run's tip."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from dlcc.case import load_case
    from dlcc.plots import ARM_SNAPSHOTS, draw_arm
    from dlcc.problem import build_problem
    from dlcc.study import run_study

    case, text = load_case("case1")
    short = case.model_copy(update={"path": case.path.model_copy(update={"duration_s": 0.3})})
    study = run_study(build_problem(short, text), exact=False)
    run = study.runs["initial_load"]
    fig, ax = plt.subplots()
    draw_arm(ax, study, run)
    links = [ln for ln in ax.lines if len(ln.get_xdata()) > 1]
    assert len(links) == ARM_SNAPSHOTS * 2
    rows = np.linspace(0, len(run.t_s) - 1, ARM_SNAPSHOTS).astype(int)
    ends = np.array([[ln.get_xdata()[-1], ln.get_ydata()[-1]] for ln in links[1::2]])
    np.testing.assert_allclose(ends, run.tip_m[rows], atol=1e-9)
    plt.close(fig)


def test_figures_drawn_on_forked_workers_are_those_drawn_here(tmp_path):
    """plot_study draws on forked processes by default (one worker, the others forked from it when it draws); the
    files are the serial ones, byte for byte, with two drawing processes and with three."""
    from dlcc.figure_workers import FigureWorkers
    from dlcc.plots import plot_study
    from dlcc.study import run_study
    from tests.cases import reduced_problem

    study = run_study(reduced_problem("case1", duration_s=0.2), exact=False)
    serial = plot_study(study, tmp_path / "serial", workers=1)
    for n in (2, 3):
        with FigureWorkers(n) as workers:
            assert workers.parallel  # forked workers on this platform, not a silent fallback
            forked = workers.draw(study, tmp_path / f"forked{n}")
        assert [f.name for f in forked] == [f.name for f in serial] and len(serial) == 7
        for a, b in zip(serial, forked, strict=True):
            assert a.read_bytes() == b.read_bytes(), (n, a.name)


@pytest.mark.parametrize("failing", [0, 2])
def test_an_error_in_a_figure_reaches_the_caller_after_every_forked_process_has_ended(tmp_path, monkeypatch, failing):
    """A figure that fails in a process forked by the worker (the path figure, 0: share 1 of 2, figure_shares) or in
    the worker itself (the flexural figure, 2: share 0) raises its own error in the caller, a forked one with its
    traceback, and the worker has no forked process left (reaped, or killed when the worker's own share failed)."""
    from pathlib import Path

    import dlcc.plots as plots
    from dlcc.figure_workers import FigureWorkers
    from dlcc.study import run_study
    from tests.cases import reduced_problem

    def failing_figure(study, out):
        raise ValueError("the figure failed")

    def failing_drawers(study):
        drawers = own_drawers(study)
        drawers[failing] = failing_figure
        return drawers

    own_drawers = plots.figure_drawers
    monkeypatch.setattr(plots, "figure_drawers", failing_drawers)  # before the worker is forked: it inherits it
    study = run_study(reduced_problem("case1", duration_s=0.2), exact=False)
    with FigureWorkers(2) as workers:
        with pytest.raises(ValueError, match="the figure failed") as raised:
            workers.draw(study, tmp_path)
        worker_pid = workers._pool._pool[0].pid  # noqa: SLF001 - the one worker, to list its processes
        children = Path(f"/proc/{worker_pid}/task/{worker_pid}/children")
        assert not children.exists() or children.read_text().split() == []
    if failing == 0:  # the forked process's own traceback, as multiprocessing's pool gives it
        assert "failing_figure" in str(raised.value.__cause__)


def test_a_figure_laid_out_once_has_the_pixels_of_matplotlibs_own_constrained_layout(tmp_path, monkeypatch):
    """save_figure computes the constrained layout once and takes the engine off before writing, so that savefig
    draws each figure once instead of twice: every figure of a study (single axes, grids, legends under the axes and
    under the figure) has the same pixels as when savefig lays it out itself."""
    import matplotlib.pyplot as plt
    import numpy as np
    from PIL import Image

    import dlcc.plots as plots
    from dlcc.study import run_study
    from tests.cases import reduced_problem

    def matplotlibs_own(fig, path):
        fig.set_layout_engine("constrained")
        fig.savefig(path, dpi=plots.FIGURE_DPI)
        plt.close(fig)
        return path

    study = run_study(reduced_problem("case1", duration_s=0.2), exact=False)
    ours = plots.plot_study(study, tmp_path / "once", workers=1)
    monkeypatch.setattr(plots, "save_figure", matplotlibs_own)
    theirs = plots.plot_study(study, tmp_path / "twice", workers=1)
    assert [f.name for f in ours] == [f.name for f in theirs] and len(ours) == 7
    for a, b in zip(ours, theirs, strict=True):
        pa, pb = np.asarray(Image.open(a)), np.asarray(Image.open(b))
        assert pa.shape == pb.shape and np.array_equal(pa, pb), a.name


def test_figure_shares_balance_the_drawing_time():
    """Each figure is drawn once, by one worker; the costliest go first to the least loaded worker, so that two workers
    on case 1's seven figures (the flexural one about twice the others) get 4 and 4 units, not round robin's 5 and 3;
    one worker draws them all, in order."""
    from dlcc.figure_workers import figure_shares
    from dlcc.plots import figure_costs
    from dlcc.study import run_study
    from tests.cases import reduced_problem

    costs = figure_costs(run_study(reduced_problem("case1", duration_s=0.2), exact=False))
    assert costs == [1.0, 1.0, 2.0, 1.0, 1.0, 1.0, 1.0]  # path, deviation, flexural (2 links), coefficients, ...
    for n in (1, 2, 3, 7, 9):
        shares = figure_shares(costs, n)
        assert sorted(i for share in shares for i in share) == list(range(len(costs)))
        loads = [sum(costs[i] for i in share) for share in shares]
        assert max(loads) - min(loads) <= max(costs)
    assert [sum(costs[i] for i in s) for s in figure_shares(costs, 2)] == [4.0, 4.0]
    assert figure_shares(costs, 1) == [list(range(7))]
