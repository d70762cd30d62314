"""Issue 13's speed targets, this tree against an older commit on the same machine in the same hour.

The development VM's speed drifts by up to 2x from day to day, so a timing is only worth comparing with one taken
beside it. This script checks the older commit out into a temporary git worktree, warms both trees' compiled
caches, and then alternates the two trees (old, new, old, new, ...) on each measurement:

* one closed-loop run of case 1 at m_e, the best of 7 in one process after a warm-up (of 3 on a full 4-element
  mesh), at 1 element per link and at 4 (the older tree's full 4-element mesh if it has no component-mode
  reduction, else both reduced below 1000 Hz);
* in a tree that has it, the same 4-element run under ``[simulation] method = "exprb43"`` at rtol 1e-5, against
  the older tree's 4-element run;
* ``dlcc run case1 --no-exact`` and ``dlcc run case1`` as whole processes (wall time);
* with ``--report``, ``dlcc report`` as a whole process (about half an hour for the code of the issue's start).

Each round runs the two trees in turn, the older first in odd rounds and this one first in even rounds; the table
gives every figure and the ratio of the medians. The processes are started with this interpreter itself, not
through a launcher such as pyenv's shims (which add about 0.35 s to every process and so pull the ratios of
whole processes towards 1). The older tree's compiled cache starts empty in its worktree, so the warm-up compiles
it (a minute or two). Not a test: run it by hand and report the figures. Each tree's output goes to the temporary
folder, which is removed at the end with the worktree::

    python benchmarks/targets.py --against 3fed43d            # the code as it was when issue 13's work began
    python benchmarks/targets.py --against HEAD~5 --rounds 5 --report
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

#: One run, best of 7 after a warm-up: runs in either tree (the module that holds ``simulate`` moved).
ONE_RUN = """
import statistics, sys, time
from dlcc.case import load_case
from dlcc.problem import build_problem
try:
    from dlcc.simulation import simulate
except ImportError:
    from dlcc.simulate import simulate
import inspect
case, text = load_case("case1")
m = case.dlcc.initial_payload_kg
reduces = "component_cutoff_hz" in inspect.signature(build_problem).parameters
for elements in (1, 4):
    kw = {} if elements == 1 else {"n_elements": 4, **({"component_cutoff_hz": 1000.0} if reduces else {})}
    p = build_problem(case, text, **kw)
    simulate(p, m)
    times = []
    for _ in range(7 if elements == 1 or reduces else 3):
        t = time.perf_counter()
        simulate(p, m)
        times.append(time.perf_counter() - t)
    print(elements, min(times), "reduced" if kw and reduces else "full")
import importlib.util
if importlib.util.find_spec("dlcc.exponential") is not None:  # the exponential method, at its matching tolerance
    sim = case.simulation.model_copy(update={"method": "exprb43", "rtol": 1e-5, "atol": 1e-7})
    p = build_problem(case.model_copy(update={"simulation": sim}), text, n_elements=4, component_cutoff_hz=1000.0)
    simulate(p, m)
    times = []
    for _ in range(7):
        t = time.perf_counter()
        simulate(p, m)
        times.append(time.perf_counter() - t)
    print("4-exprb43", min(times), "reduced")
"""

#: The 4-element run under ``[simulation] method = "exprb43"`` at rtol 1e-5 (about DOP853's accuracy at 1e-6), in a
#: tree that has it; compared with the older tree's 4-element run at its defaults.
EXPRB43_RUN = "one run, 4 elements, exprb43 at rtol 1e-5"

#: The targets of issue 13 and the issue's own figures (measured on the day it was filed) [s].
TARGETS = {"one run, 1 element": (0.05, "0.13–0.17"), "one run, 4 elements": (0.15, "3.5"),
           EXPRB43_RUN: (0.15, "3.5"),
           "dlcc run case1 --no-exact": (2.0, "3.6"), "dlcc run case1": (3.0, "5.7"), "dlcc report": (180.0, "651")}


def _env(tree: Path) -> dict[str, str]:
    """The environment that runs ``tree``'s code: the tree first on the import path, before any installed copy."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(tree), env.get("PYTHONPATH", "")) if p)
    return env


def _cli(tree: Path, args: list[str], cwd: Path) -> float:
    """Wall time [s] of ``dlcc ARGS`` as a whole process of ``tree``'s code."""
    start = time.perf_counter()
    subprocess.run([sys.executable, "-c", "from dlcc.cli import console_main; console_main()", *args], cwd=cwd,
                   env=_env(tree), check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - start


def _one_run(tree: Path, cwd: Path) -> dict[str, tuple[float, str]]:
    """Best one-run time [s] and model at 1 and 4 elements in ``tree``."""
    out = subprocess.run([sys.executable, "-c", ONE_RUN], cwd=cwd, env=_env(tree), check=True, capture_output=True,
                         text=True).stdout
    rows = {}
    for line in out.splitlines():
        elements, best, model = line.split()
        plural = "s" if elements != "1" else ""
        label = EXPRB43_RUN if elements == "4-exprb43" else f"one run, {elements} element{plural}"
        rows[label] = (float(best), model)
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--against", required=True, help="the older commit (a git revision)")
    ap.add_argument("--rounds", type=int, default=3, help="alternations of each measurement (default 3)")
    ap.add_argument("--report", action="store_true", help="also time `dlcc report` (slow)")
    args = ap.parse_args()
    repo = Path(__file__).resolve().parents[1]
    with tempfile.TemporaryDirectory(prefix="dlcc-targets-") as scratch:
        work = Path(scratch)
        old = work / "old"
        added = subprocess.run(["git", "-C", str(repo), "worktree", "add", "--detach", "-f", str(old), args.against],
                               capture_output=True, text=True)
        if added.returncode != 0:
            sys.exit(f"targets.py: cannot check out {args.against!r}: {added.stderr.strip()}")
        try:
            _measure(old, repo, work, args.rounds, args.report)
        finally:
            subprocess.run(["git", "-C", str(repo), "worktree", "remove", "--force", str(old)], check=False)
            subprocess.run(["git", "-C", str(repo), "worktree", "prune"], check=False)


def _measure(old: Path, new: Path, work: Path, rounds: int, report: bool) -> None:
    """Warm both trees, then ``rounds`` alternations of every measurement; print the markdown table."""
    trees = {"old": old, "new": new}
    times: dict[str, dict[str, list[float]]] = {t: {} for t in trees}
    models: dict[str, dict[str, str]] = {t: {} for t in trees}
    for name, tree in trees.items():  # compiles each tree's kernels into its own cache if they are not there
        print(f"warming {name} ...", file=sys.stderr, flush=True)
        _cli(tree, ["run", "case1", "--out", str(work / f"warm-{name}")], work)
    commands = [("dlcc run case1 --no-exact", ["run", "case1", "--no-exact"]), ("dlcc run case1", ["run", "case1"])]
    if report:
        commands.append(("dlcc report", ["report"]))
    for k in range(rounds):
        for name in ("old", "new") if k % 2 == 0 else ("new", "old"):
            tree = trees[name]
            print(f"round {k + 1} of {rounds}: {name}", file=sys.stderr, flush=True)
            for label, (best, model) in _one_run(tree, work).items():
                times[name].setdefault(label, []).append(best)
                models[name][label] = model
            for label, cmd in commands:
                if label == "dlcc report" and k > 0:
                    continue  # one report per tree
                out = work / f"{name}-{'-'.join(cmd)}-{k}"
                times[name].setdefault(label, []).append(_cli(tree, [*cmd, "--out", str(out)], work))
    print("| target | issue's figure [s] | old [s] | new [s] | new / old | target / issue's figure |")
    print("|---|---|---|---|---|---|")
    for label, (target, issue) in TARGETS.items():
        if label not in times["new"]:
            continue
        old_label = label if label in times["old"] else "one run, 4 elements"  # the older tree has no exprb43
        o, n = times["old"][old_label], times["new"][label]
        note = f" ({models['old'][old_label]} / {models['new'][label]})" if label in models["new"] else ""
        issue_s = [float(v) for v in issue.split("–")]
        goal = "–".join(f"{target / v:.2f}" for v in sorted(issue_s, reverse=True))
        print(f"| {label}{note}, ≤ {target:g} s | {issue} | {', '.join(f'{v:.3f}' for v in o)} | "
              f"{', '.join(f'{v:.3f}' for v in n)} | {statistics.median(n) / statistics.median(o):.2f} | "
              f"{goal} |", flush=True)


if __name__ == "__main__":
    main()
