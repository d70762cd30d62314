"""Ctrl-C as a terminal sends it: SIGINT to the whole process group, while simulations are running.

Each command must stop within about a second (a compiled kernel in flight is not waited for),
exit 130, leave its run log closed and marked interrupted, and keep every finished sweep row.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from dlcc.log.reader import read_log

#: Seconds allowed between Ctrl-C and the process's exit: the issue's "about a second", with room for a
#: loaded CI machine (the measured figure is 0.02-0.03 s).
STOP_WITHIN_S = 3.0


def _default_sigint() -> None:
    """Ctrl-C's default disposition in the child, as a terminal's foreground job has it: a job a shell starts in
    the background (``cmd &`` without job control, as CI runners may) inherits SIGINT ignored, and the command
    would then run to its end."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _start(*args: object) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "dlcc.cli", *map(str, args)], start_new_session=True,
                            preexec_fn=_default_sigint, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _wait_for(condition, proc: subprocess.Popen, timeout_s: float = 120.0) -> None:
    t_end = time.monotonic() + timeout_s
    while not condition():
        assert proc.poll() is None, f"the command ended before it could be interrupted: {proc.communicate()}"
        assert time.monotonic() < t_end, "the command never reached the point to interrupt"
        time.sleep(0.05)


def _interrupt(proc: subprocess.Popen) -> tuple[float, str]:
    """Ctrl-C to the process group; (seconds until exit, stderr)."""
    t0 = time.monotonic()
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    return time.monotonic() - t0, err


def _no_process_left(marker: Path) -> bool:
    """No process (a sweep worker, say) still has ``marker`` on its command line or in its arguments."""
    ps = subprocess.run(["ps", "-eo", "pid,ppid,args"], capture_output=True, text=True).stdout
    return str(marker) not in ps


@pytest.mark.slow
def test_run_stops_at_once_and_marks_its_log_interrupted(tmp_path):
    out = tmp_path / "run"
    proc = _start("run", "case1", "--elements", "4", "--out", out)  # 4 elements: seconds per simulation
    _wait_for(lambda: (out / "run.mcap").exists(), proc)
    time.sleep(1.0)  # inside the first two simulations
    waited_s, err = _interrupt(proc)
    assert proc.returncode == 130, err
    assert waited_s < STOP_WITHIN_S
    assert err.strip().endswith("dlcc: interrupted")
    assert "Traceback" not in err
    log = read_log(out / "run.mcap")
    assert log.metadata["status"] == {"status": "interrupted", "message": "stopped by the user (Ctrl-C)"}
    assert not (out / "result.json").exists()  # nothing half-written, nothing pretending to be complete


@pytest.mark.slow
def test_sweep_stops_its_workers_at_once_and_keeps_finished_rows(tmp_path):
    out = tmp_path / "sweep"
    table = out / "sweep.csv"
    proc = _start("sweep", "case1", "--vary", "links.0.area_moment_m4=log:1e-8:1e-7:40", "--workers", "2",
                  "--no-plots", "--out", out)
    _wait_for(lambda: table.exists() and len(table.read_text().splitlines()) >= 3, proc)  # two rows done
    waited_s, err = _interrupt(proc)
    assert proc.returncode == 130, err
    assert waited_s < STOP_WITHIN_S
    assert "Traceback" not in err
    time.sleep(0.5)
    assert _no_process_left(out), "a sweep worker outlived the interrupted sweep"
    lines = table.read_text().splitlines()
    assert 3 <= len(lines) < 41
    assert all(line.count(",") == lines[0].count(",") for line in lines[1:] if '"' not in line)


@pytest.mark.slow
def test_validate_stops_at_once_with_both_logs_marked_interrupted(tmp_path):
    """Ctrl-C while MuJoCo runs beside the analytic study (thread pools, rollouts): both logs closed, no result."""
    out = tmp_path / "validate"
    proc = _start("validate", "case3", "--no-plots", "--out", out)
    _wait_for(lambda: (out / "mujoco.mcap").exists() and (out / "analytic.mcap").exists(), proc)
    time.sleep(2.0)  # the analytic study and the early MuJoCo runs are under way
    waited_s, err = _interrupt(proc)
    assert proc.returncode == 130, err
    assert waited_s < STOP_WITHIN_S
    assert "Traceback" not in err
    for name in ("analytic", "mujoco"):
        assert read_log(out / f"{name}.mcap").metadata["status"]["status"] == "interrupted"
    assert not (out / "validation.json").exists()
