"""Cost of the MCAP run log on a whole case-1 study (not a test: run by hand).

    python benchmarks/bench_log.py [CASE] [--repeat N]

Alternates studies with and without the log (the log includes its final drain
and file close) and prints best and median wall times of each, and the process
CPU time (all threads). The CPU time is the robust figure: the writer runs in a
background thread, so on a machine with a spare core the wall-time cost is lower
than the CPU cost, and on a single core it is at most the CPU cost.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

from dlcc.app import open_run_log, study_with_log
from dlcc.case import load_case
from dlcc.problem import build_problem
from dlcc.study import run_study


def logged_study(problem, path: Path) -> None:
    """The study as ``dlcc run`` logs it, until the file is complete."""
    log = open_run_log(problem, path)
    study_with_log(problem, log)
    log.wait()


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("case", nargs="?", default="case1")
    ap.add_argument("--repeat", type=int, default=7)
    args = ap.parse_args()
    case, text = load_case(args.case)
    problem = build_problem(case, text)
    run_study(problem)  # warm up
    plain, logged, cpu_plain, cpu_logged = [], [], [], []
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(args.repeat):
            t, c = time.perf_counter(), time.process_time()
            run_study(problem)
            plain.append(time.perf_counter() - t)
            cpu_plain.append(time.process_time() - c)
            t, c = time.perf_counter(), time.process_time()
            logged_study(problem, Path(tmp) / "run.mcap")
            logged.append(time.perf_counter() - t)
            cpu_logged.append(time.process_time() - c)
        size = (Path(tmp) / "run.mcap").stat().st_size
    for name, xs, cs in (("without log", plain, cpu_plain), ("with log", logged, cpu_logged)):
        print(f"{name}: wall best {min(xs):.3f} s, median {statistics.median(xs):.3f} s; "
              f"CPU best {min(cs):.3f} s, median {statistics.median(cs):.3f} s")
    print(f"wall overhead: best vs best {min(logged) / min(plain) - 1:+.1%}, median vs median "
          f"{statistics.median(logged) / statistics.median(plain) - 1:+.1%}")
    print(f"CPU overhead: best vs best {min(cpu_logged) / min(cpu_plain) - 1:+.1%}, median vs median "
          f"{statistics.median(cpu_logged) / statistics.median(cpu_plain) - 1:+.1%}; log size {size / 1e6:.2f} MB")


if __name__ == "__main__":
    main()
