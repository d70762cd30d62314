"""The ``dlcc`` command line."""

from __future__ import annotations

import argparse
import gc
import json
import os
import sys
import time
import traceback
from pathlib import Path

from dlcc.errors import DlccError
from dlcc.files import (
    no_empty_output_folders_on_failure,
    output_files,
    output_folder,
    stale_outputs_note,
    write_text_atomic,
)
from dlcc.parallel import was_interrupted

DEFAULT_CASE = "case1"


def _whole_number(minimum: int):
    """An argparse type: a whole number of at least ``minimum`` (argparse names the option when it is not)."""
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be a whole number, got {text!r}") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"must be at least {minimum}, got {value}")
        return value
    return parse


def _positive_seconds(text: str) -> float:
    """An argparse type: a positive, finite time [s] (argparse names the option when it is not)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a time in seconds, got {text!r}") from None
    if not 0.0 < value < float("inf"):
        raise argparse.ArgumentTypeError(f"must be a positive time in seconds, got {text}")
    return value


def _parser() -> argparse.ArgumentParser:
    from dlcc import __version__

    p = argparse.ArgumentParser(
        prog="dlcc",
        description="Dynamic load carrying capacity (DLCC) of flexible-link arms on a moving base "
                    "under closed-loop control (Korayem & Firouzy).")
    p.add_argument("--version", action="version", version=f"dlcc {__version__}")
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
    _cutoff_option(run)
    run.add_argument("--no-exact", action="store_true", help="skip the exact capacity search")
    _controller_option(run)
    run.add_argument("--no-plots", action="store_true", help="do not write figures")
    run.add_argument("--no-log", action="store_true", help="do not write the MCAP run log DIR/run.mcap")
    run.add_argument("--log-step", type=float, default=None, metavar="S",
                     help="spacing of the logged samples [s], to a whole number of output samples (default 0.002; "
                          "0 = every output sample)")
    run.add_argument("--log-search", action="store_true",
                     help="also log every simulation of the exact search (exact_search_N)")
    replay = sub.add_parser(
        "replay", help="read an MCAP run log: summary, figures, resimulation, overlay of two logs",
        description="List a log's channels, message counts, duration and recorded summary, and regenerate "
                    "the figures from the log alone into DIR. With --resimulate, re-run every logged run from "
                    "the embedded case and print the largest difference from the logged signals. With two "
                    "logs, overlay their tip deviations (DIR/deviation_overlay.png) and print the difference.")
    replay.add_argument("logs", nargs="+", type=Path, metavar="LOG.mcap", help="one or two log files")
    replay.add_argument("--out", type=Path, default=None, help="folder for figures (default: LOG folder/replay)")
    replay.add_argument("--resimulate", action="store_true", help="re-run from the embedded case and compare")
    export = sub.add_parser("export", help="write one CSV or Parquet table per channel of an MCAP run log",
                            description="Write one table per channel of the log into DIR (column log_time_s, "
                                        "then the flattened message fields: deviation_m.x, theta_rad[0], ...), as "
                                        "CSV and/or Parquet (for pandas and polars; needs pyarrow). The "
                                        "foxglove.SceneUpdate channels (3-D drawings of the links) are not tables "
                                        "and are skipped.")
    export.add_argument("log", type=Path, metavar="LOG.mcap")
    export.add_argument("--csv", type=Path, default=None, metavar="DIR", help="write CSV files into DIR")
    export.add_argument("--parquet", type=Path, default=None, metavar="DIR", help="write Parquet files into DIR")
    comp = sub.add_parser(
        "compare", help="closed-loop vs open-loop DLCC (the paper's comparison)",
        description="Run the DLCC study under feedback-linearization control and open loop (rigid-link inverse "
                    "dynamics of the desired motion with the payload, no feedback) and write DIR/compare.json "
                    "(both DLCCs by the paper method and exact, bindings, ratios) and overlay figures of path, "
                    "deviation and torques.")
    comp.add_argument("case", nargs="?", default=DEFAULT_CASE, help="case file or shipped case name")
    comp.add_argument("--out", type=Path, default=None, help="output folder (default: out/CASE-compare)")
    comp.add_argument("--elements", type=int, default=None, metavar="N", help="elements per link")
    _cutoff_option(comp)
    comp.add_argument("--no-exact", action="store_true", help="paper method only")
    _controller_option(comp)
    rep = sub.add_parser(
        "report", help="regenerate the reproduction report of the paper's three case studies",
        description="Run cases 1-3 closed and open loop with sensitivity sweeps (damping ratio, elbow branch, "
                    "element count), search every combination of the paper's open readings for its published DLCC, "
                    "and write DIR/reproduction.md with figures in DIR/figures/.")
    rep.add_argument("--out", type=Path, default=Path("docs"), help="output folder (default: docs)")
    rep.add_argument("--cases", nargs="+", default=["case1", "case2", "case3"], help="cases to include")
    rep.add_argument("--workers", type=_whole_number(1), default=None, metavar="N",
                     help="worker processes for the sweeps")
    rep.add_argument("--duration", type=_positive_seconds, default=None, metavar="S",
                     help="override every case's path.duration_s [s], for quick checks of the report's "
                          "machinery only: the motions, and so every figure, then differ from the paper's, and a "
                          "short one can be too fast for the arm (at 0.2 s case 3 diverges at m_e)")
    rep.add_argument("--no-reading-search", action="store_true",
                     help="skip the search over the paper's open readings (about half of the report's time)")
    rep.add_argument("--no-controllers", action="store_true",
                     help="skip the section on the other controllers (analytic and MuJoCo)")
    sweep = sub.add_parser(
        "sweep", help="DLCC over a grid of case-file variations (local processes or a Dask cluster)",
        description="Evaluate the DLCC (paper method and exact) for every combination of the --vary values, "
                    "or for --samples random combinations, and append one row per design to DIR/sweep.csv "
                    "as it finishes (status, message, DLCC, binding constraint, peak deviation and torque "
                    "usage, wall time). Figures: DIR/dlcc_vs_FIELD.png and, with two fields, DIR/heatmap.png. "
                    "FIELD is a dotted path into the case file (links.0.area_moment_m4, path.duration_s, "
                    "links.*.motor.stall_torque_nm); SPEC is a,b,c or lin:START:STOP:N or log:START:STOP:N.")
    sweep.add_argument("case", help="case file (.toml) or shipped case name")
    sweep.add_argument("--vary", action="append", required=True, metavar="FIELD=SPEC",
                       help="a field and its values (repeat for a grid)")
    sweep.add_argument("--out", type=Path, default=None, help="output folder (default: out/CASE-sweep)")
    sweep.add_argument("--samples", type=_whole_number(1), default=None, metavar="K",
                       help="evaluate K random designs of the grid (seeded)")
    sweep.add_argument("--seed", type=_whole_number(0), default=0, help="seed of --samples (default 0)")
    sweep.add_argument("--workers", type=_whole_number(1), default=None, metavar="N",
                       help="local worker processes (default: all cores; 1 = in this process)")
    sweep.add_argument("--scheduler", default=None, metavar="ADDRESS",
                       help="run on an existing Dask cluster, e.g. tcp://host:8786")
    sweep.add_argument("--resume", action="store_true", help="keep DIR/sweep.csv and compute the missing designs")
    sweep.add_argument("--no-exact", action="store_true", help="paper method only")
    _controller_option(sweep)
    sweep.add_argument("--no-plots", action="store_true", help="do not write figures")
    val = sub.add_parser(
        "validate", help="cross-check the analytic model against MuJoCo (flexible links, slider base)",
        description="Measure the first clamped frequency of every link (Euler-Bernoulli, finite elements, MuJoCo rod); "
                    "run the analytic DLCC study; at the no-load, initial-load and exact-DLCC payloads run MuJoCo "
                    "under the same controller (closed loop) and with the analytic torques replayed (open loop); "
                    "run the DLCC procedure on MuJoCo both ways. Writes DIR/validation.json, overlay figures and "
                    "the run logs DIR/analytic.mcap and DIR/mujoco.mcap; prints a side-by-side table.")
    val.add_argument("case", nargs="?", default=DEFAULT_CASE, help="case file or shipped case name")
    val.add_argument("--out", type=Path, default=None, help="output folder (default: out/CASE-validate)")
    val.add_argument("--segments", type=int, default=None, metavar="N", help="MuJoCo rod segments per link")
    val.add_argument("--timestep", type=float, default=None, metavar="S", help="MuJoCo time step [s]")
    val.add_argument("--link-model", choices=("hinge_chain", "flex"), default=None,
                     help="MuJoCo link: rigid segments joined by hinge springs, or a 1D flex rod (default: the case's)")
    val.add_argument("--integrator", choices=("implicitfast", "discrete"), default=None,
                     help="MuJoCo integrator (default: the case's; docs/mujoco.md)")
    val.add_argument("--elements", type=int, default=8, metavar="N",
                     help="analytic elements per link (default 8; with the default --cutoff, converged)")
    _cutoff_option(val, "1000 Hz: two modes per link on the shipped cases, within 0.07 %% of the full 8-element "
                        "model")
    val.add_argument("--no-exact", action="store_true", help="skip the exact capacity searches")
    _controller_option(val)
    val.add_argument("--no-mujoco-dlcc", action="store_true", help="do not run the DLCC procedure on MuJoCo")
    val.add_argument("--no-plots", action="store_true", help="do not write figures")
    val.add_argument("--no-log", action="store_true", help="do not write the MCAP run logs")
    mj = sub.add_parser("mjcf", help="write the MuJoCo model (MJCF) of cases",
                        description="Write the MJCF of each case, carrying its initial payload, at the case's "
                                    "MuJoCo resolution (default: all shipped cases into out/mjcf; --out models "
                                    "regenerates the shipped ones in a source checkout).")
    mj.add_argument("cases", nargs="*", default=None, help="case files or shipped names (default: case1-3)")
    mj.add_argument("--out", type=Path, default=Path("out") / "mjcf", help="output folder (default: out/mjcf)")
    modes = sub.add_parser(
        "modes", help="natural frequencies of the arm with its joints locked",
        description="Natural frequencies (Hz) of the arm linearized at the initial configuration of "
                    "the path with base and joints locked (initial payload on), and of each link "
                    "alone as a clamped-free beam beside Euler-Bernoulli theory.")
    modes.add_argument("case", nargs="?", default=DEFAULT_CASE, help="case file or shipped case name")
    modes.add_argument("--elements", type=int, default=None, metavar="N", help="elements per link")
    _cutoff_option(modes)
    modes.add_argument("--json", action="store_true", help="print JSON instead of a table")
    ctl = sub.add_parser(
        "controllers", help="list the controllers, their parameters and the gains they derive for a case",
        description="List every controller a case's [control] table can select with type = NAME (or --controller "
                    "NAME on run, compare, validate and sweep), its parameters with their defaults, and the gains "
                    "it derives for CASE.")
    ctl.add_argument("case", nargs="?", default=DEFAULT_CASE, help="case whose derived gains are shown")
    ctl.add_argument("--json", action="store_true", help="print JSON (a list of objects with name and parameters)")
    return p


def _cutoff_option(parser: argparse.ArgumentParser, default_text: str = "the case's [simulation] "
                   "component_cutoff_hz, unset: the full mesh") -> None:
    parser.add_argument("--cutoff", type=float, default=None, metavar="HZ",
                        help="reduce each link to its fixed-interface modes below HZ and its tip displacement and "
                             f"slope (Craig-Bampton; inf: the full mesh; default: {default_text})")


def _controller_option(parser: argparse.ArgumentParser) -> None:
    from dlcc.controllers import BY_NAME

    parser.add_argument("--controller", choices=list(BY_NAME), default=None, metavar="NAME",
                        help="run under this controller with its default gains instead of the case's [control] "
                             f"table ({', '.join(BY_NAME)}; see `dlcc controllers`)")


#: Commands that simulate (and so may have to compile the kernels first).
_SIMULATING = {"run", "compare", "report", "sweep", "validate", "controllers"}


_COMPILATION_ANNOUNCED: list[bool] = []  # the notice is given once per process


def _announce_compilation(method: str = "exprb43", controller: str = "feedback_linearization") -> None:
    """One line on stderr when the kernel of integration ``method`` for ``controller``'s right-hand side is not
    cached yet (first run, after an upgrade, or a case whose controller runs with another method or right-hand side);
    the defaults are the paper's law's."""
    from dlcc.rate_kinds import RATE_LINEARIZED, RATE_MEASURED
    from dlcc.simulation import INTEGRATORS
    from fem_model.kernel_cache import is_compiled

    # dlcc.rate_kinds.rate_kind of the closed loop: the paper's law on its own model, or a measured-state law
    kind = RATE_LINEARIZED if controller == "feedback_linearization" else RATE_MEASURED
    if not _COMPILATION_ANNOUNCED and not is_compiled(INTEGRATORS[method].kernel(kind)):
        _COMPILATION_ANNOUNCED.append(True)
        print("dlcc: compiling the numerical kernels (first run only, about 40 s on 2 cores)", file=sys.stderr,
              flush=True)


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    try:
        if args.command in _SIMULATING:
            _announce_compilation()
        with no_empty_output_folders_on_failure():
            return COMMANDS[args.command](args)
    except DlccError as err:
        print(f"dlcc: error: {err}", file=sys.stderr)
        return 2
    except (KeyboardInterrupt, SystemError) as err:
        if not was_interrupted(err):
            raise
        print("dlcc: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


#: Exit status after Ctrl-C (128 + SIGINT, the shell's convention).
EXIT_INTERRUPTED = 130
#: Exit status of an error that is not the package's (a bug; its traceback is printed).
EXIT_INTERNAL_ERROR = 3


def console_main() -> None:
    """The ``dlcc`` executable: :func:`main`, then exit with its status.

    After Ctrl-C, :func:`main` has closed the run logs (marked interrupted) and the pools have
    cancelled their queued work (:mod:`dlcc.parallel`); simulations still running inside a compiled
    kernel or a MuJoCo rollout cannot be interrupted, so the process ends without waiting for
    their threads. An error outside the package's tree (:class:`DlccError`) is a bug: its traceback is printed and
    the exit status is :data:`EXIT_INTERNAL_ERROR`, so that a script can tell it from an infeasible case (1).
    """
    try:
        code = main()
    except Exception:  # noqa: BLE001 - a bug: shown whole, with a status of its own
        traceback.print_exc()
        print("dlcc: internal error (a bug, not a problem of the case): please report it with the traceback above",
              file=sys.stderr)
        code = EXIT_INTERNAL_ERROR
    if code == EXIT_INTERRUPTED:
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)
    # The interpreter's shutdown runs the cyclic garbage collector over every object still alive (numba's
    # type system, the problem's arrays): 0.15-0.2 s of a 2 s run. Frozen objects are still freed by reference
    # counting, but objects in reference cycles are then left unfinalized: every output (result files, run
    # logs, figures) is written and closed explicitly before this line, none relies on a finalizer.
    gc.freeze()
    sys.exit(code)


def _validate(args: argparse.Namespace) -> int:
    from dlcc.progress import SimulationProgress
    from mujoco_sim import settings_for
    from mujoco_sim.app import validate
    from mujoco_sim.validate import expected_validation_runs, plot_validation, summary_table

    t0 = time.perf_counter()
    case, text = _load_case(args.case, args.controller)
    settings = settings_for(case, segments_per_link=args.segments, timestep_s=args.timestep,
                            link_model=args.link_model, integrator=args.integrator)
    out = args.out or Path("out") / f"{case.name}-validate"  # made by validate once the settings are checked
    # k of about N runs (the searches decide N), and a line on stderr per run
    bar = SimulationProgress(f"{case.name} validate", expected_validation_runs(
        case, exact=not args.no_exact, mujoco_dlcc=not args.no_mujoco_dlcc), lines=True)
    with bar:
        run = validate(case, text, out, args.elements, args.cutoff, settings, exact=not args.no_exact,
                       mujoco_dlcc=not args.no_mujoco_dlcc, logs=not args.no_log, on_simulation=bar)
    try:
        print(summary_table(run.result))
        print(f"wrote {run.path}")
        if not args.no_plots:
            files = plot_validation(run.validation, out)
            print(f"wrote {len(files)} figures to {out}/")
    finally:  # also on Ctrl-C in the figures: the process must not end while a log is being finished
        run.wait()
    for log in run.logs:
        print(f"wrote the run log {log.path}")
    print(f"{time.perf_counter() - t0:.1f} s in all")
    return 0


def _report(args: argparse.Namespace) -> int:
    from dlcc.progress import StageProgress
    from dlcc.reproduce import build_report, report_stages

    cases, searches, ctl = tuple(args.cases), not args.no_reading_search, not args.no_controllers
    with StageProgress("report", report_stages(cases, searches, ctl), lines=True) as stage:
        path = build_report(output_folder(args.out), cases, args.workers, args.duration,
                            reading_search=searches, controllers=ctl, on_stage=stage)
    print(f"wrote {path}")
    return 0


def _mjcf(args: argparse.Namespace) -> int:
    from dlcc.case import load_case
    from mujoco_sim import settings_for
    from mujoco_sim.mjcf import build_mjcf

    names = args.cases or ["case1", "case2", "case3"]
    cases = [load_case(name)[0] for name in names]
    for i, case in enumerate(cases):  # each is written to <its name>.xml
        earlier = [n for n, c in zip(names[:i], cases[:i], strict=True) if c.name == case.name]
        if earlier:
            raise DlccError(f"{earlier[0]} and {names[i]} are both named {case.name!r} (their `name` field), so both "
                            f"would be written to {case.name}.xml: give them different names, or write each with "
                            "its own --out")
    out = output_folder(args.out)
    for case in cases:
        path = out / f"{case.name}.xml"
        write_text_atomic(path, build_mjcf(case, case.dlcc.initial_payload_kg, settings_for(case)))
        print(f"wrote {path}")
    return 0


def _load_case(case: str, controller: str | None = None):
    """The case and its text, with ``--controller`` applied."""
    from dlcc.case import load_case, with_controller

    c, text = load_case(case)
    c, text = with_controller(c, text, controller) if controller else (c, text)
    from dlcc.simulation import integration_method

    _announce_compilation(integration_method(c), c.control.type)  # each method and right-hand side compiles apart
    return c, text


def _load(case: str, elements: int | None, controller: str | None = None, cutoff_hz: float | None = None):
    """The problem of a case with ``--controller``, ``--elements`` and ``--cutoff`` applied (checked by the schema)."""
    from dlcc.case import with_overrides
    from dlcc.problem import build_problem

    c, text = _load_case(case, controller)
    return build_problem(with_overrides(c, elements, cutoff_hz), text)


def _controllers(args: argparse.Namespace) -> int:
    from dlcc.controllers import describe

    problem = _load(args.case, None)
    rows = describe(problem)
    if args.json:
        print(json.dumps(rows, indent=2, default=float))
        return 0
    for r in rows:
        print(f"{r['name']}{' (default)' if r['default'] else ''}: {r['summary']}")
        for k, v in r["parameters"].items():
            print(f"    {k} = {v['default']!r}: {v['description']}")
        gains = ", ".join(f"{k} = {_fmt_gain(v)}" for k, v in r["gains"].items())
        print(f"    gains for {problem.name}: {gains}")
    return 0


def _fmt_gain(v) -> str:
    if isinstance(v, list):
        return "[" + ", ".join(f"{x:.4g}" for x in v) + "]"
    return f"{v:.4g}" if isinstance(v, float) else str(v)


def _run(args: argparse.Namespace) -> int:
    from dlcc.app import open_run_log, study_with_log
    from dlcc.figure_workers import FigureWorkers
    from dlcc.progress import SimulationProgress
    from dlcc.report import result_dict, summary_table
    from dlcc.study import StudyStatus, expected_simulations

    t0 = time.perf_counter()
    if args.no_log and (args.log_search or args.log_step is not None):
        raise DlccError(f"{'--log-search' if args.log_search else '--log-step'} shapes the run log, which --no-log "
                        "leaves out: drop one of them")
    problem = _load(args.case, args.elements, args.controller, args.cutoff)
    out = output_folder(args.out or Path("out") / problem.name)
    before, written = output_files(out), [out / "result.json"]
    # forked before any thread starts: its worker loads matplotlib while the study runs
    with FigureWorkers(1 if args.no_plots else None) as figures:
        log = None if args.no_log else open_run_log(problem, out / "run.mcap", args.elements, args.cutoff,
                                                    args.log_step)
        with SimulationProgress(f"{problem.name} run", expected_simulations(problem.case, not args.no_exact)) as bar:
            # the log finishes writing while the summary and the figures are made
            study = study_with_log(problem, log, exact=not args.no_exact, log_search=args.log_search,
                                   on_simulation=bar, result_dir=out)
        try:
            print(summary_table(result_dict(study)))
            print(f"wrote {out / 'result.json'}")
            if not args.no_plots:
                files = figures.draw(study, out)
                written += files
                print(f"wrote {len(files)} figures to {out}/")
        finally:  # also on Ctrl-C in the figures: the process must not end while the log is being finished
            if log is not None:
                log.wait()
    if log is not None:
        written.append(log.path)
        print(f"wrote the run log {log.path}")
    if note := stale_outputs_note(out, before, written):
        print(note, file=sys.stderr)
    print(f"{time.perf_counter() - t0:.1f} s in all")
    return 0 if study.status == StudyStatus.OK else 1


def _replay(args: argparse.Namespace) -> int:
    from dlcc.log.overlay import overlay
    from dlcc.log.reader import read_log
    from dlcc.log.replay import describe, replot
    from mujoco_sim.replay import SUMMARY_FORMATTERS, resimulate  # analytic runs, and MuJoCo ones on MuJoCo

    if len(args.logs) > 2:
        raise DlccError(f"replay takes one or two logs, got {len(args.logs)}")
    logs = [read_log(p) for p in args.logs]
    out = output_folder(args.out or args.logs[0].parent / "replay")
    for log in logs:
        print(describe(log, SUMMARY_FORMATTERS))
    if len(logs) == 2:
        both = overlay(logs[0], logs[1], out)
        print(f"deviation difference (A = {args.logs[0]}, B = {args.logs[1]}):")
        for note in both.notes:
            print(f"  note: {note}")
        for label, d in both.runs.items():
            print(f"  {label}: peak A {d.peak_deviation_a_m:.4g} m, peak B {d.peak_deviation_b_m:.4g} m, "
                  f"max |A - B| {d.max_difference_m:.3g} m, RMS {d.rms_difference_m:.3g} m, "
                  f"NRMSE {d.deviation_nrmse:.3g} (t = {d.compared_from_s:.4g}–{d.compared_to_s:.4g} s, "
                  f"{d.samples} samples)")
        print(f"wrote {both.figure}")
    else:
        files = replot(logs[0], out)
        print(f"wrote {len(files)} figures from the log to {out}/")
    if args.resimulate:
        for log in logs:
            diffs = resimulate(log)
            print(f"resimulation of {log.path} from its embedded case (largest |logged - new|):")
            for label, d in diffs.items():
                print(f"  {label}: theta {d['theta_rad']:.3g} rad, flexural {d['flexural']:.3g}, "
                      f"torque {d['torque_nm']:.3g} N·m, tip {d['tip_m']:.3g} m, base force "
                      f"{d['base_force_n']:.3g} N over {d['samples_compared']} samples")
    return 1 if any(log.error for log in logs) else 0


def _export(args: argparse.Namespace) -> int:
    from dlcc.log.export import export_csv, export_parquet, scene_channels
    from dlcc.log.reader import read_log

    targets = [(fmt, option, folder, fn) for fmt, option, folder, fn in (
        ("CSV", "--csv", args.csv, export_csv), ("Parquet", "--parquet", args.parquet, export_parquet)) if folder]
    if not targets:
        raise DlccError("export needs --csv DIR and/or --parquet DIR")
    # checked before reading the log
    folders = [(fmt, output_folder(folder, option), fn) for fmt, option, folder, fn in targets]
    log = read_log(args.log)
    if log.error:
        print(f"dlcc: warning: {log.error}", file=sys.stderr)
    for fmt, folder, fn in folders:
        files = fn(log, folder)
        print(f"wrote {len(files)} {fmt} files to {folder}/")
    scenes = scene_channels(log)
    if scenes:
        print(f"skipped {len(scenes)} foxglove.SceneUpdate channels (3-D link drawings for Foxglove, not tables; "
              "their shapes are the exported flexural coordinates)")
    return 1 if log.error else 0


def _compare(args: argparse.Namespace) -> int:
    from dlcc.comparison import compare, compare_table, write_compare
    from dlcc.progress import SimulationProgress
    from dlcc.study import expected_simulations

    problem = _load(args.case, args.elements, args.controller, args.cutoff)
    out = output_folder(args.out or Path("out") / f"{problem.name}-compare")
    expected = 2 * expected_simulations(problem.case, not args.no_exact)
    with SimulationProgress(f"{problem.name} compare", expected) as bar:
        comparison = compare(problem, exact=not args.no_exact, on_simulation=bar)
    files = write_compare(comparison, out)
    print(compare_table(comparison))
    print(f"wrote {files[0]} and {len(files) - 1} figures to {out}/")
    return 0


def _sweep(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from dlcc.case import parse_case, parse_case_text, read_case_text, resolve_case_path
    from dlcc.controllers import default_spec
    from dlcc.sweep import check_designs, parse_vary, plot_sweep, read_table, run_sweep
    from dlcc.sweep_identity import check_resume, sweep_identity

    path = resolve_case_path(args.case)
    base = parse_case_text(read_case_text(path), path)
    name = parse_case(base, repr(str(path))).name
    if args.controller:
        base["control"] = default_spec(args.controller).model_dump(exclude_none=True)
    fields = [parse_vary(v) for v in args.vary]
    out = output_folder(args.out or Path("out") / f"{name}-sweep")
    table = out / "sweep.csv"
    n_total = check_designs(base, fields, args.samples, args.seed)  # a misspelt field stops here, before any run
    n_done = len(read_table(table)) if args.resume else 0
    if n_done:  # refused before any connection or run (run_sweep checks it too)
        check_resume(table, sweep_identity(base, not args.no_exact, [f for f, _ in fields]))
    client = None
    if args.scheduler:
        from distributed import Client

        try:
            client = Client(args.scheduler, timeout="10s")
        except (OSError, ValueError, TimeoutError) as err:  # a malformed address, or no scheduler there
            raise DlccError(f"--scheduler {args.scheduler}: cannot reach a Dask scheduler there ({err})") from None
    counts = {"done": 0, "failed": 0}
    bar = tqdm(total=max(n_total - n_done, 0), desc=f"{name} sweep", unit="design", disable=None, file=sys.stderr)

    def progress(row: dict) -> None:
        counts["done"] += 1
        counts["failed"] += row["status"] != "ok"
        bar.set_postfix(done=counts["done"], failed=counts["failed"])
        bar.update()

    try:
        res = run_sweep(base, fields, table, samples=args.samples, seed=args.seed, exact=not args.no_exact,
                        workers=args.workers, client=client, resume=args.resume, progress=progress)
    finally:
        bar.close()
        if client is not None:
            client.close()
    rate = res.computed / res.wall_time_s if res.wall_time_s > 0 else float("nan")
    print(f"{name}: {len(res.rows)} designs in {table} ({res.computed} computed, {res.skipped} kept from "
          f"before, {res.failed} not ok) in {res.wall_time_s:.1f} s, {rate:.2f} designs/s")
    if not args.no_plots:
        files = plot_sweep(res, out)
        print(f"wrote {len(files)} figures to {out}/")
    return 0


def _modes(args: argparse.Namespace) -> int:
    from dlcc.frequencies import arm_modes

    modes = arm_modes(_load(args.case, args.elements, cutoff_hz=args.cutoff))
    if args.json:
        print(json.dumps(modes.to_dict(), indent=2))
        return 0
    print(f"{modes.case}: arm with base and joints locked at t = 0, payload {modes.payload_kg:g} kg")
    print("  " + ", ".join(f"{f:.2f}" for f in modes.locked_joints_hz) + " Hz")
    for lk in modes.links:
        reduced = ("" if lk.component_modes is None else
                   f" reduced to {lk.component_modes} fixed-interface mode(s) and the tip")
        print(f"link {lk.link} alone, clamped-free, {lk.n_elements} element(s){reduced}:")
        print(f"  {'mode':>4}  {'FE [Hz]':>10}  {'Euler-Bernoulli [Hz]':>20}  {'error':>8}")
        for k, (a, b) in enumerate(zip(lk.fe_hz, lk.euler_bernoulli_hz, strict=True)):
            print(f"  {k + 1:>4}  {a:>10.3f}  {b:>20.3f}  {100 * (a - b) / b:>7.3f}%")
    return 0


#: Each command's handler: parse → call the library → print; exit status.
COMMANDS = {"run": _run, "replay": _replay, "export": _export, "sweep": _sweep, "compare": _compare,
             "validate": _validate, "mjcf": _mjcf, "controllers": _controllers, "report": _report, "modes": _modes}


if __name__ == "__main__":  # pragma: no cover
    console_main()
