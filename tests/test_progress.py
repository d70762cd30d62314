"""Progress bars: k of N with an estimated N that grows when passed, silent when not on a terminal."""

from __future__ import annotations

import io
import subprocess
import sys
from types import SimpleNamespace

from dlcc.progress import SimulationProgress, StageProgress


def _result(payload_kg: float = 0.5):
    return SimpleNamespace(payload_kg=payload_kg, engine="analytic", status="completed", wall_time_s=0.1)


def test_the_estimate_grows_when_passed_and_ends_at_the_count(monkeypatch):
    monkeypatch.setattr(sys, "stderr", io.StringIO())  # a drawn bar, kept off the test's output
    bar = SimulationProgress("test", expected=4, show=True)
    for _ in range(3):
        bar("no_load", _result())
    assert (bar.count, bar.total) == (3, 4)
    for _ in range(4):
        bar("exact_search", _result())
    assert bar.count == 7 and bar.total >= 7
    bar.close()
    assert bar.total == 7


def test_stage_bar_counts_a_stage_done_when_the_next_begins_and_the_last_at_close():
    stage = StageProgress("report", total=3, show=False)
    stage("a")
    assert stage.done == 0  # a stage is done when the next one begins
    stage("b")
    stage("c")
    assert stage.done == 2
    stage.close()
    assert stage.done == 3 and stage.stages == ["a", "b", "c"]
    stage.close()  # closing twice does not count the last stage twice
    assert stage.done == 3


def test_stage_lines_name_each_finished_stage_k_of_n_without_a_bar(monkeypatch):
    """A piped ``dlcc report`` (no bar) still says which stage ended, k of N, and how long it took."""
    err = io.StringIO()
    monkeypatch.setattr(sys, "stderr", err)
    with StageProgress("report", total=2, show=False, lines=True) as stage:
        stage("case1: closed and open loop")
        stage("case1: sensitivity")
    lines = err.getvalue().splitlines()
    assert len(lines) == 2
    assert lines[0].startswith("report: stage 1 of 2 done in ") and lines[0].endswith(" s: case1: closed and open loop")
    assert lines[1].startswith("report: stage 2 of 2 done in ") and lines[1].endswith(" s: case1: sensitivity")
    assert len(stage.stage_times_s) == 2 and all(t >= 0.0 for t in stage.stage_times_s)
    assert "%|" not in err.getvalue()  # no bar drawn


def test_a_stage_stopped_by_an_error_is_not_reported_done(monkeypatch):
    err = io.StringIO()
    monkeypatch.setattr(sys, "stderr", err)
    try:
        with StageProgress("report", total=3, show=False, lines=True) as stage:
            stage("first")
            stage("second")
            raise KeyboardInterrupt
    except KeyboardInterrupt:
        pass
    lines = err.getvalue().splitlines()
    assert lines[0].startswith("report: stage 1 of 3 done in ")
    assert lines[1].startswith("report: stage 2 of 3 stopped after ") and lines[1].endswith(" s: second")
    assert len(lines) == 2 and stage.done == 1


def test_piped_run_prints_the_summary_alone_on_stdout(tmp_path):
    """Not on a terminal: no bar anywhere, the summary on stdout, nothing on stdout but the summary."""
    proc = subprocess.run([sys.executable, "-m", "dlcc.cli", "run", "case1", "--no-exact", "--no-plots", "--no-log",
                           "--out", tmp_path], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    assert "%|" not in proc.stderr and "%|" not in proc.stdout
    assert proc.stdout.splitlines()[0].startswith("case ")
