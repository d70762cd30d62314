"""Design studies: the DLCC over a grid of case-file variations, in parallel.

A design is the case with some fields replaced (``--vary links.0.area_moment_m4=log:1e-8:1e-7:5``).
Each design is an independent ``run_study``; designs run in local processes
(:func:`dlcc.parallel.process_map_unordered`, stopped at once by Ctrl-C) or on a Dask cluster
(``dask.distributed``), and every finished design is appended to the table at once, so an interrupted sweep keeps
its rows and ``resume`` computes only the missing ones. Before any run, every design is
validated against the case schema (:func:`check_designs`): a field the case does not have or a
value its schema refuses stops the sweep with one message. A design that fails while it runs
(unreachable path, diverging simulation, infeasible even without load) is a row with its status
and message.
"""

from __future__ import annotations

import copy
import csv
import itertools
import json
import math
import multiprocessing as mp
import time
from collections.abc import Callable, Iterator
from contextlib import closing
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from dlcc.capacity import SearchStatus
from dlcc.columns import column_max
from dlcc.errors import CaseFileError, DlccError
from dlcc.parallel import process_map_unordered
from dlcc.study import RunLabel, StudyStatus, has_paper_method_capacity
from dlcc.sweep_identity import case_record, check_resume, sweep_identity, write_identity

if TYPE_CHECKING:
    from dlcc.shared_runs import SharedRuns

#: Columns of the result table after the varied fields.
RESULT_COLUMNS = [
    "status", "message", "load_coefficient", "dlcc_kg", "dlcc_additional_kg", "exact_dlcc_kg",
    "exact_status", "binding_constraint", "binding_joint", "binding_time_s", "exact_binding_constraint",
    "exact_binding_joint", "exact_binding_time_s", "peak_deviation_m", "peak_torque_usage", "wall_time_s",
]


# ---------------------------------------------------------------------------- specifications
def parse_values(spec: str) -> list[Any]:
    """Values of a ``--vary`` spec: ``a,b,c``, ``lin:start:stop:n`` or ``log:start:stop:n``.

    Numbers are read as int or float, anything else stays a string (for ``path.elbow=up,down``).
    """
    spec = spec.strip()
    for kind in ("lin", "log"):
        if spec.startswith(kind + ":"):
            parts = spec.split(":")
            if len(parts) != 4:
                raise CaseFileError(f"range {spec!r} must be {kind}:START:STOP:N")
            try:
                a, b, n = float(parts[1]), float(parts[2]), int(parts[3])
            except ValueError:
                raise CaseFileError(f"range {spec!r}: START and STOP must be numbers, N an integer") from None
            if n < 1:
                raise CaseFileError(f"range {spec!r}: N must be >= 1")
            if kind == "log":
                if a <= 0 or b <= 0:
                    raise CaseFileError(f"log range {spec!r} needs positive ends")
                return _tidy(np.geomspace(a, b, n))
            return _tidy(np.linspace(a, b, n))
    values = [v.strip() for v in spec.split(",")]
    if not any(values):
        raise CaseFileError(f"empty value list {spec!r}")
    if not all(values):
        raise CaseFileError(f"value list {spec!r} has an empty item: give values separated by single commas")
    return [_number(v) for v in values]


def _tidy(values: np.ndarray) -> list[float]:
    """Range values without float noise (1.275, not 1.2750000000000001): 12 significant digits."""
    return [float(f"{v:.12g}") for v in values]


def _number(text: str) -> Any:
    for conv in (int, float):
        try:
            return conv(text)
        except ValueError:
            pass
    return text


def parse_vary(arg: str) -> tuple[str, list[Any]]:
    """``FIELD=SPEC`` → (field path, values)."""
    field, sep, spec = arg.partition("=")
    if not sep or not field.strip():
        raise CaseFileError(f"--vary needs FIELD=SPEC, got {arg!r}")
    return field.strip(), parse_values(spec)


def set_field(data: dict, path: str, value: Any) -> None:
    """Set ``path`` (dots; list indices as numbers; ``*`` = every list entry) in a case dict, in place."""
    parts = path.split(".")

    def walk(node: Any, i: int, where: str) -> None:
        key = parts[i]
        last = i == len(parts) - 1
        if isinstance(node, list):
            if key == "*":
                for k in range(len(node)):
                    walk_into(node, k, i, f"{where}.{k}")
                return
            if not key.isdigit() or int(key) >= len(node):
                raise CaseFileError(f"field {path!r}: {where or 'the case'} is a list of {len(node)}, "
                                    f"{key!r} is not an index into it")
            walk_into(node, int(key), i, f"{where}.{key}")
        elif isinstance(node, dict):
            if last:
                node[key] = value
            elif key not in node:
                raise CaseFileError(f"field {path!r}: no {key!r} under {where or 'the case'}")
            else:
                walk(node[key], i + 1, f"{where}.{key}".lstrip("."))
        else:
            raise CaseFileError(f"field {path!r}: {where} is a value, not a table")

    def walk_into(node: list, k: int, i: int, where: str) -> None:
        if i == len(parts) - 1:
            node[k] = value
        else:
            walk(node[k], i + 1, where.lstrip("."))

    walk(data, 0, "")


def designs(fields: list[tuple[str, list[Any]]], samples: int | None = None, seed: int = 0
            ) -> list[dict[str, Any]]:
    """The full grid of field values, or ``samples`` distinct random points of it (seeded).

    Raises
    ------
    CaseFileError
        If two fields name the same case field, or overlap (``links.*.length_m`` and ``links.0.length_m``): the
        grid would hold designs that are not what their row says.
    """
    names = [f for f, _ in fields]
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            if _overlap(a, b):
                same = "are the same field" if a == b else "overlap (a * covers every index)"
                raise CaseFileError(f"--vary {a!r} and --vary {b!r} {same}: give each case field once")
    grid = [dict(zip(names, combo, strict=True)) for combo in itertools.product(*(v for _, v in fields))]
    if samples is not None and samples < len(grid):
        pick = np.random.default_rng(seed).choice(len(grid), size=samples, replace=False)
        grid = [grid[i] for i in sorted(pick)]
    return grid


def _overlap(a: str, b: str) -> bool:
    """Whether two field paths can name the same case field, or one a table that holds the other (``*`` matches any
    index)."""
    def same(x: str, y: str) -> bool:
        return x == y or "*" in (x, y) or (x.isdigit() and y.isdigit() and int(x) == int(y))  # 01 is index 1

    return all(same(x, y) for x, y in zip(a.split("."), b.split("."), strict=False))


def check_designs(base_case: dict, fields: list[tuple[str, list[Any]]], samples: int | None = None,
                  seed: int = 0) -> int:
    """Validate every design of the sweep before any runs; the number of designs.

    Raises
    ------
    CaseFileError
        Naming the design and the field, for a field the case does not have (a misspelt
        ``--vary``) or a value its schema refuses.
    """
    from dlcc.case import parse_case

    grid = designs(fields, samples, seed)
    for overrides in grid:
        data = design_data(base_case, overrides)
        shown = ", ".join(f"{k} = {v!r}" for k, v in overrides.items())
        parse_case(data, f"(sweep design {shown})")
    return len(grid)


# ---------------------------------------------------------------------------- one design
def design_data(base_case: dict, overrides: dict[str, Any]) -> dict:
    """The case dict of one design: ``base_case`` with ``overrides`` set (a copy)."""
    data = copy.deepcopy(base_case)
    for path, value in overrides.items():
        set_field(data, path, value)
    return data


def evaluate_design(base_case: dict, overrides: dict[str, Any], exact: bool = True,
                    simulator: SharedRuns | None = None, threads: int = 1) -> dict[str, Any]:
    """Run the DLCC study of one design and return its table row (never raises on a bad design).

    ``simulator`` runs the study's simulations (:func:`dlcc.study.run_study`): a
    :class:`dlcc.shared_runs.SharedRuns` shared with other designs (its exact search's through
    :meth:`~dlcc.shared_runs.SharedRuns.stopping`), or None for fresh ones; ``threads`` run its batches of
    independent payloads (the study's ``workers``; the rows do not depend on it).
    """
    from dlcc.case import parse_case
    from dlcc.problem import build_problem
    from dlcc.study import run_study

    t0 = time.perf_counter()
    row: dict[str, Any] = {k: None for k in RESULT_COLUMNS}
    row.update(overrides)
    try:
        # the row reads none of the study's checks: the verification runs run only as the exact search's known
        # payloads
        study = run_study(build_problem(parse_case(design_data(base_case, overrides), "(sweep design)")),
                          exact=exact, workers=threads, simulator=simulator, checks=False,
                          search_simulator=simulator.stopping if simulator is not None else None)
    except DlccError as err:
        row.update(status=StudyStatus.FAILED, message=str(err).replace("\n", " "))
    else:
        c = study.coefficients
        loaded = study.runs[RunLabel.INITIAL_LOAD]
        row.update(status=study.status, message="", load_coefficient=c.coefficient, dlcc_kg=c.dlcc_as_printed_kg,
                   dlcc_additional_kg=c.dlcc_additional_kg, binding_constraint=c.binding.constraint,
                   binding_joint=c.binding.joint, binding_time_s=c.binding.time_s,
                   peak_deviation_m=loaded.peak_deviation_m,
                   peak_torque_usage=max(column_max(loaded.torque_usage)))
        if study.exact is not None:
            e = study.exact
            row.update(exact_dlcc_kg=e.payload_kg, exact_status=e.status)
            if e.binding is not None:
                row.update(exact_binding_constraint=e.binding.constraint, exact_binding_joint=e.binding.joint,
                           exact_binding_time_s=e.binding.time_s)
    row["wall_time_s"] = time.perf_counter() - t0
    return row


def iterate_designs(base_case: dict, group: list[dict[str, Any]], exact: bool = True,
                    threads: int = 1) -> Iterator[dict[str, Any]]:
    """The row of each design, in order, as each is done; designs that move alike (:func:`motion_groups`) share
    their runs (:class:`dlcc.shared_runs.SharedRuns`, within its memory budget). ``threads``: as in
    :func:`evaluate_design`."""
    from dlcc.shared_runs import SharedRuns

    shared = SharedRuns()
    for overrides in group:
        yield evaluate_design(base_case, overrides, exact, shared, threads)


def evaluate_designs(base_case: dict, group: list[dict[str, Any]], exact: bool = True,
                     threads: int = 1) -> list[dict[str, Any]]:
    """All the rows of :func:`iterate_designs` (the task of a worker process)."""
    return list(iterate_designs(base_case, group, exact, threads))


def design_threads(groups: int, workers: int) -> int:
    """Threads for each design's batches on ``workers`` processes with ``groups`` tasks to share out.

    One while there are enough tasks to keep every worker busy (a batch's second payload is dropped when its
    first fails: run at once, on a busy machine, it costs a simulation for nothing), else ``workers``: the last
    tasks of a short sweep run alone, and their batches then use the idle cores (case 2's sensitivity to the
    element count, whose 3-element design takes three quarters of it).
    """
    return 1 if groups >= 2 * workers else workers


def motion_groups(base_case: dict, pending: list[dict[str, Any]], workers: int) -> list[list[int]]:
    """Indices into ``pending`` grouped by design motion (:func:`dlcc.shared_runs.case_motion_key`): the designs
    of a group differ only in their motors and their accuracy bound, and share their runs.

    With several workers a group has at most ``ceil(len(pending) / (4 workers))`` designs, so that a sweep of
    motors alone still keeps every worker busy; a design whose case does not parse is a group of its own (its
    row says why).
    """
    from dlcc.case import parse_case
    from dlcc.shared_runs import case_motion_key

    by_key: dict[str, list[int]] = {}
    for i, overrides in enumerate(pending):
        try:
            key = case_motion_key(parse_case(design_data(base_case, overrides)))
        except DlccError:
            key = f"unparsed {i}"
        by_key.setdefault(key, []).append(i)
    size = len(pending) if workers <= 1 else max(1, math.ceil(len(pending) / (4 * workers)))
    return [g[k:k + size] for g in by_key.values() for k in range(0, len(g), size)]


# ---------------------------------------------------------------------------- the table
def _key(row: dict[str, Any], names: list[str]) -> tuple[str, ...]:
    return tuple(repr(_number(str(row[n]))) for n in names)


def read_table(path: Path) -> list[dict[str, Any]]:
    """Rows of a (possibly interrupted) sweep table, typed as the rows :func:`run_sweep` computes (so a resumed
    sweep's rows are alike, old and new); a torn last line is dropped."""
    if not path.is_file():
        return []
    with open(path, newline="") as f:
        text = f.read()
    lines = text.splitlines()
    if lines and not text.endswith("\n"):  # the last row was being written when the sweep stopped
        lines = lines[:-1]
    if not lines:
        return []
    rows = list(csv.DictReader(lines))
    return [_typed_row(r) for r in rows if None not in r and None not in r.values() and r.get("status")]


#: The result columns read back as numbers, and as whole numbers (the rest: text, empty for none).
_FLOAT_COLUMNS = {"load_coefficient", "dlcc_kg", "dlcc_additional_kg", "exact_dlcc_kg", "binding_time_s",
                  "exact_binding_time_s", "peak_deviation_m", "peak_torque_usage", "wall_time_s"}
_INT_COLUMNS = {"binding_joint", "exact_binding_joint"}


def _typed_row(cells: dict[str, str]) -> dict[str, Any]:
    """A table row with the types of a row just computed (:func:`evaluate_design`): numbers as numbers, ±inf and NaN
    as floats, an empty cell as None, the statuses as their enums, a varied field's value as in ``--vary``."""
    row: dict[str, Any] = {}
    for name, text in cells.items():
        if name not in RESULT_COLUMNS:
            row[name] = _number(text)
        elif name == "status":
            row[name] = StudyStatus(text)
        elif name == "message":
            row[name] = text
        elif text == "":
            row[name] = None
        elif name in _FLOAT_COLUMNS:
            row[name] = float(text)
        elif name in _INT_COLUMNS:
            row[name] = int(text)
        elif name == "exact_status":
            row[name] = SearchStatus(text)
        else:
            row[name] = text
    return row


@dataclass(frozen=True)
class SweepResult:
    """Status of a sweep: the table file and how many designs did what."""

    table: Path
    fields: list[str]
    rows: list[dict[str, Any]]
    computed: int
    skipped: int  # designs already in the table (``resume``) or in ``known_rows``
    failed: int
    wall_time_s: float


def run_sweep(
    base_case: dict,
    fields: list[tuple[str, list[Any]]],
    table: Path,
    *,
    samples: int | None = None,
    seed: int = 0,
    exact: bool = True,
    workers: int | None = None,
    client: Any = None,
    resume: bool = False,
    progress: Callable[[dict[str, Any]], None] | None = None,
    known_rows: dict[str, dict[str, Any]] | None = None,
) -> SweepResult:
    """Evaluate every design and append each row to ``table`` (CSV) as soon as it is done (on worker processes or a
    cluster, as soon as its group of designs that move alike is done: :func:`execute_designs`).

    Parameters
    ----------
    base_case : dict
        The case as read from TOML.
    fields : list of (field path, values)
    table : Path
        CSV file, created or (with ``resume``) completed.
    samples, seed : optional
        Evaluate ``samples`` random grid points instead of the full grid.
    exact : bool
        Also run the exact capacity search for each design.
    workers : int, optional
        Local worker processes (default: CPU count; 1 runs in this process).
    client : dask.distributed.Client, optional
        Run on this Dask cluster instead of local processes.
    resume : bool
        Keep the rows already in ``table`` and compute only the missing designs.
    progress : callable, optional
        Called with each finished row.
    known_rows : dict, optional
        Results of designs evaluated before, by :func:`design_key`, which several sweeps of one case share (the
        report's sensitivity sweeps each hold the case's own design): a design found there is not evaluated
        again, its row is those results with this sweep's field values; the rows evaluated here are added.
    """
    t0 = time.perf_counter()
    names = [f for f, _ in fields]
    todo = designs(fields, samples, seed)
    for path, _ in fields:  # fail fast on a misspelt field, before any work
        set_field(copy.deepcopy(base_case), path, fields[names.index(path)][1][0])
    columns = names + RESULT_COLUMNS
    identity = sweep_identity(base_case, exact, names)
    done_rows = read_table(table) if resume else []
    if done_rows and list(done_rows[0]) != columns:
        raise CaseFileError(f"cannot resume {table}: its columns {list(done_rows[0])} do not match this sweep")
    if done_rows:
        check_resume(table, identity)
    done = {_key(r, names) for r in done_rows}
    pending = [d for d in todo if _key(d, names) not in done]
    known = {} if known_rows is None else known_rows
    # parsing each design costs a little: only where rows are shared
    keys = [None if known_rows is None else design_key(base_case, d, exact) for d in pending]
    taken = [{**known[k], **d} for d, k in zip(pending, keys, strict=True) if k in known]
    to_run = [(d, k) for d, k in zip(pending, keys, strict=True) if k not in known]
    table.parent.mkdir(parents=True, exist_ok=True)
    write_identity(table, identity)
    with open(table, "w", newline="") as f:  # rewrite the intact rows, then append as designs finish
        writer = csv.DictWriter(f, fieldnames=columns)
        writer.writeheader()
        writer.writerows({k: _cell(row.get(k)) for k in columns} for row in done_rows)
        f.flush()
        rows = list(done_rows)

        def record(row: dict[str, Any]) -> None:
            writer.writerow({k: _cell(row.get(k)) for k in columns})
            f.flush()
            rows.append(row)
            if progress is not None:
                progress(row)

        for row in taken:
            record(row)
        with closing(execute_designs(base_case, [d for d, _ in to_run], exact, workers, client)) as finished:
            for i, row in finished:  # closing: an interrupt stops the worker processes at once
                record(row)
                if to_run[i][1] is not None:
                    known[to_run[i][1]] = {k: row.get(k) for k in RESULT_COLUMNS}
    failed = sum(1 for r in rows if r["status"] != "ok")
    return SweepResult(table, names, rows, len(to_run), len(todo) - len(to_run), failed,
                       time.perf_counter() - t0)


def design_key(base_case: dict, overrides: dict[str, Any], exact: bool = True) -> str | None:
    """What makes a design's row: its parsed case but its name and description, as canonical JSON
    (:func:`dlcc.sweep_identity.case_record`; a field set to its default is
    the same design as one left out, but for ``simulation.rtol`` and ``atol``, whose default is unset: the method's
    own; set to that value they are another key for the same runs), and whether the exact search runs; None for a
    design that does not parse (its row says why, each time)."""
    try:
        case = case_record(design_data(base_case, overrides))
    except DlccError:
        return None
    return json.dumps({"exact": exact, "case": case}, sort_keys=True)


def _cell(v: Any) -> Any:
    if isinstance(v, float) and not math.isfinite(v):
        return "inf" if v > 0 else "-inf" if v < 0 else "nan"
    return "" if v is None else v


def execute_designs(base_case: dict, pending: list[dict], exact: bool = True, workers: int | None = None,
                    client: Any = None) -> Iterator[tuple[int, dict[str, Any]]]:
    """Evaluate each design (a dict of field overrides); yield ``(index into pending, row)`` as each finishes.

    Designs that move alike share their simulations (:class:`dlcc.shared_runs.SharedRuns`). Serially they are
    evaluated in order, each row as it is done, with one ``SharedRuns`` (its memory budget bounds what it keeps);
    on worker processes or a Dask cluster each group of :func:`motion_groups` goes to one worker, and its rows
    come when the whole group is done (a group holds at most ceil(designs / (4 workers)) designs).
    """
    if not pending:
        return
    n = workers or mp.cpu_count()
    if client is None and n <= 1:  # in order, row by row (an interrupted serial sweep keeps every finished design)
        yield from enumerate(iterate_designs(base_case, pending, exact))
        return
    cluster = sum(client.nthreads().values()) if client is not None else 0
    groups = motion_groups(base_case, pending, cluster or n)
    if client is not None:
        from distributed import as_completed as dask_completed

        futures = {client.submit(evaluate_designs, base_case, [pending[i] for i in g], exact, pure=False): g
                   for g in groups}
        for fut in dask_completed(list(futures)):
            yield from zip(futures[fut], fut.result())
        return
    threads = design_threads(len(groups), n)
    jobs = [(base_case, [pending[i] for i in g], exact, threads) for g in groups]
    for k, rows in process_map_unordered(evaluate_designs, jobs, n):
        yield from zip(groups[k], rows)


# ---------------------------------------------------------------------------- figures
def plot_sweep(result: SweepResult, out_dir: Path) -> list[Path]:
    """The DLCC figures against each varied field, and, when two fields vary, a heat map of each design's exact
    DLCC (the paper method's C m_e where the sweep ran without the exact search; its title says which)."""
    import matplotlib.pyplot as plt

    from dlcc.plots import save_figure

    def num(v: Any) -> float:
        try:
            return float(v)
        except (TypeError, ValueError):
            return float("nan")

    def numeric(name: str) -> bool:
        return all(isinstance(_number(str(r[name])), (int, float)) for r in rows)

    def has_exact(r: dict) -> bool:  # an exact capacity of 0 kg (infeasible without load) is a capacity
        return r["exact_dlcc_kg"] is not None

    def kg(r: dict, key: str) -> float:
        """A DLCC of a row; none from the paper method where the arm is infeasible without load (eq. 19's value
        is negative there, case 3's −4284 kg, and would crush the scale of every capacity beside it)."""
        if key != "exact_dlcc_kg" and not has_paper_method_capacity(r["status"]):
            return float("nan")
        return num(r[key])

    rows = [r for r in result.rows if r["status"] != StudyStatus.FAILED]  # infeasible designs still have values
    files: list[Path] = []
    if not rows:
        return files
    for name in result.fields:
        xs = [r[name] for r in rows]
        is_numeric = numeric(name)
        fig, ax = plt.subplots(figsize=(6.4, 4.0))
        for key, label, style in (("exact_dlcc_kg", "exact DLCC", "o"), ("dlcc_kg", "paper method, C m_e", "s"),
                                  ("dlcc_additional_kg", "paper method, (1 + C) m_e", "^")):
            ys = [kg(r, key) for r in rows]
            if all(np.isnan(ys)):  # e.g. no exact search: no empty legend entry
                continue
            ax.plot([num(x) for x in xs] if is_numeric else [str(x) for x in xs], ys, style, ms=4, label=label,
                    alpha=0.8)
        none = [x for x, r in zip(xs, rows, strict=True) if not has_paper_method_capacity(r["status"])]
        if none:  # no capacity at all: drawn at 0 kg, so that the field's whole range shows
            ax.plot([num(x) for x in none] if is_numeric else [str(x) for x in none], [0.0] * len(none), "x",
                    color="tab:red", ms=6, label="infeasible without load (no capacity)")
        if is_numeric and len({num(x) for x in xs}) > 2 and min(num(x) for x in xs) > 0 and \
                max(num(x) for x in xs) / min(num(x) for x in xs) > 20:
            ax.set_xscale("log")
        ax.set_xlabel(name)
        ax.set_ylabel("payload [kg]")
        ax.set_title(f"DLCC against {name}")
        ax.legend(fontsize=8)
        files.append(save_figure(fig, out_dir / f"dlcc_vs_{name.replace('.', '_').replace('*', 'all')}.png"))
    if len(result.fields) == 2:
        a, b = result.fields
        # a numeric field's values in order, a text field's (path.elbow) as they come
        key = {f: (num if numeric(f) else str) for f in (a, b)}

        def categories(f: str) -> list:
            values = [key[f](r[f]) for r in rows]
            return sorted(set(values)) if key[f] is num else list(dict.fromkeys(values))

        xa, xb = categories(a), categories(b)
        grid = np.full((len(xb), len(xa)), np.nan)
        no_capacity = False  # a cell left blank because the arm is infeasible without load
        for r in rows:
            value = kg(r, "exact_dlcc_kg" if has_exact(r) else "dlcc_kg")
            no_capacity |= not has_exact(r) and not has_paper_method_capacity(r["status"])
            grid[xb.index(key[b](r[b])), xa.index(key[a](r[a]))] = value
        exact = {has_exact(r) for r in rows}
        shown = ("exact DLCC" if exact == {True} else "paper-method DLCC, C m_e" if exact == {False} else
                 "exact DLCC (paper method's C m_e where none)")
        reasons = ["infeasible without load"] * no_capacity + ["failed"] * (len(rows) < len(result.rows))
        blank = f" (blank: {', '.join(reasons)})" if reasons and np.isnan(grid).any() else ""
        # laid out by the constrained engine from the start: a colorbar made without it takes its room from the
        # axes' grid, which that engine cannot lay out afterwards (matplotlib divides by the grid's zero margins)
        fig, ax = plt.subplots(figsize=(6.4, 4.8), layout="constrained")
        im = ax.imshow(grid, origin="lower", aspect="auto", cmap="viridis")
        ax.set_xticks(range(len(xa)), [f"{x:.3g}" if key[a] is num else x for x in xa], rotation=45)
        ax.set_yticks(range(len(xb)), [f"{x:.3g}" if key[b] is num else x for x in xb])
        ax.set_xlabel(a)
        ax.set_ylabel(b)
        fig.colorbar(im, label=f"{shown} [kg]")
        ax.set_title(shown + blank)
        files.append(save_figure(fig, out_dir / "heatmap.png"))
    return files
