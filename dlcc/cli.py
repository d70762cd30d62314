"""The ``dlcc`` command line."""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from fem_model.errors import DlccError

DEFAULT_CASE = "case1"


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="dlcc",
        description="Dynamic load carrying capacity (DLCC) of flexible-link arms on a moving base "
                    "under feedback-linearization control (Korayem & Firouzy).")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    run = sub.add_parser(
        "run", help="compute the DLCC of a case (paper method and exact search)",
        description="Simulate the case without load and with its initial load, compute the paper's "
                    "load coefficients (eqs. 11-19) and DLCC (both readings of eq. 19), verify them, "
                    "and search the exact DLCC by simulation. Writes DIR/result.json and PNG figures "
                    "(path, deviation, torques with bounds, flexural variables, load coefficients).")
    run.add_argument("case", nargs="?", default=DEFAULT_CASE,
                     help=f"case file (.toml) or shipped case name (default: {DEFAULT_CASE})")
    run.add_argument("--out", type=Path, default=None, help="output folder (default: out/CASE)")
    run.add_argument("--elements", type=int, default=None, metavar="N",
                     help="finite elements per link (overrides the case file)")
    run.add_argument("--no-exact", action="store_true", help="skip the exact capacity search")
    run.add_argument("--no-plots", action="store_true", help="do not write figures")
    modes = sub.add_parser(
        "modes", help="natural frequencies of the arm with its joints locked",
        description="Natural frequencies (Hz) of the arm linearized at the initial configuration of "
                    "the path with base and joints locked (initial payload on), and of each link "
                    "alone as a clamped-free beam beside Euler-Bernoulli theory.")
    modes.add_argument("case", nargs="?", default=DEFAULT_CASE, help="case file or shipped case name")
    modes.add_argument("--elements", type=int, default=None, metavar="N", help="elements per link")
    modes.add_argument("--json", action="store_true", help="print JSON instead of a table")
    return p


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    try:
        if args.command == "run":
            return _run(args)
        return _modes(args)
    except DlccError as err:
        print(f"dlcc: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("dlcc: interrupted", file=sys.stderr)
        return 130


def _load(case: str, elements: int | None):
    from dlcc.case import load_case
    from dlcc.problem import build_problem

    if elements is not None and not 1 <= elements <= 64:
        raise DlccError(f"--elements must be between 1 and 64, got {elements}")
    c, text = load_case(case)
    return build_problem(c, text, n_elements=elements)


def _run(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from dlcc.report import result_dict, summary_table, write_result
    from dlcc.study import run_study

    t0 = time.perf_counter()
    problem = _load(args.case, args.elements)
    out = args.out or Path("out") / problem.name
    bar = tqdm(desc=f"{problem.name}: simulations", unit="sim", delay=1.0, leave=False,
               disable=None)

    def progress(label: str, r) -> None:
        bar.set_postfix_str(f"{label} {r.payload_kg:.3f} kg")
        bar.update()

    try:
        study = run_study(problem, exact=not args.no_exact, on_simulation=progress)
    finally:
        bar.close()
    res = result_dict(study)
    path = write_result(study, out)
    print(summary_table(res))
    print(f"wrote {path}")
    if not args.no_plots:
        from dlcc.plots import plot_study

        files = plot_study(study, out)
        print(f"wrote {len(files)} figures to {out}/ ({time.perf_counter() - t0:.1f} s in all)")
    return 0 if study.status == "ok" else 1


def _modes(args: argparse.Namespace) -> int:
    import numpy as np

    from fem_model.modes import (
        euler_bernoulli_frequencies_hz,
        link_frequencies_hz,
        locked_joint_frequencies_hz,
    )

    problem = _load(args.case, args.elements)
    arm = problem.arm_with_payload(problem.case.dlcc.initial_payload_kg)
    q0 = np.zeros(arm.n_q)
    q0[:2] = problem.base_ref[0, :2]
    q0[arm.theta_index] = problem.joint_ref[0, 0]
    arm_hz = locked_joint_frequencies_hz(arm, q0)
    links = []
    for i, s in enumerate(arm.links):
        fe = link_frequencies_hz(arm, i)
        eb = euler_bernoulli_frequencies_hz(s.length_m, s.mass_per_length_kg_m, s.flexural_rigidity_nm2,
                                            len(fe))
        links.append({"link": i + 1, "n_elements": s.n_elements, "fe_hz": fe.tolist(),
                      "euler_bernoulli_hz": eb.tolist()})
    res = {"case": problem.name, "payload_kg": arm.payload_kg, "locked_joints_hz": arm_hz.tolist(),
           "links_clamped_free": links}
    if args.json:
        print(json.dumps(res, indent=2))
        return 0
    print(f"{problem.name}: arm with base and joints locked at t = 0, payload {arm.payload_kg:g} kg")
    print("  " + ", ".join(f"{f:.2f}" for f in arm_hz) + " Hz")
    for lk in links:
        print(f"link {lk['link']} alone, clamped-free, {lk['n_elements']} element(s):")
        print(f"  {'mode':>4}  {'FE [Hz]':>10}  {'Euler-Bernoulli [Hz]':>20}  {'error':>8}")
        for k, (a, b) in enumerate(zip(lk["fe_hz"], lk["euler_bernoulli_hz"])):
            print(f"  {k + 1:>4}  {a:>10.3f}  {b:>20.3f}  {100 * (a - b) / b:>7.3f}%")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
