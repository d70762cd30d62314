"""The study's result as JSON and as a printed summary table."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np

from dlcc.capacity import capacity_ending
from dlcc.coefficients import json_number
from dlcc.controllers import module_of
from dlcc.files import write_text_atomic
from dlcc.paper import PAPER_DLCC_KG
from dlcc.study import StudyResult


def plain_json(obj):
    """JSON-safe copy: dataclasses to dicts, arrays to lists, ±inf/NaN to strings."""
    if dataclasses.is_dataclass(obj):
        return {f.name: plain_json(getattr(obj, f.name)) for f in dataclasses.fields(obj) if f.repr}
    if isinstance(obj, dict):
        return {str(k): plain_json(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [plain_json(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return plain_json(obj.tolist())
    if isinstance(obj, (np.floating, float)):
        f = float(obj)
        return f if math.isfinite(f) else ("inf" if f > 0 else "-inf" if f < 0 else "nan")
    if isinstance(obj, np.integer):
        return int(obj)
    return obj


def _to_dict(result) -> dict | None:
    return None if result is None else result.to_dict()


def result_dict(study: StudyResult) -> dict:
    """The content of ``result.json``."""
    c = study.coefficients
    p = study.problem
    out = {
        "case": p.name,
        "status": study.status,
        "controller": controller_dict(p),
        "n_elements": [s.n_elements for s in p.arm.links],
        **({"component_cutoff_hz": p.component_cutoff_hz,
            "component_modes": [s.component_modes for s in p.arm.links]}
           if any(s.component_modes is not None for s in p.arm.links) else {}),
        "initial_payload_kg": c.initial_payload_kg,
        "accuracy_bound_m": p.case.dlcc.accuracy_bound_m,
        "load_coefficient": c.coefficient,
        "load_coefficient_eq16_as_printed": c.coefficient_as_printed,
        "dlcc_kg": c.dlcc_as_printed_kg,
        "dlcc_total_kg": c.dlcc_total_kg,
        "dlcc_additional_kg": c.dlcc_additional_kg,
        "eq19_readings": {
            "dlcc_kg": "eq. 19 as printed: C * m_e",
            "dlcc_total_kg": "reading 'C * m_e is the total payload' (= dlcc_kg)",
            "dlcc_additional_kg": "reading 'C * m_e is added to m_e': total payload (1 + C) * m_e",
        },
        "accuracy_denominator_m": c.accuracy_denominator_m,
        "accuracy_unbounded_by_method": c.accuracy_unbounded,
        "binding": c.binding.to_dict(),
        "verification": _to_dict(study.verification),
        "verification_additional": _to_dict(study.verification_additional),
        "exact_dlcc_kg": None,
        "exact": None,
        "exact_over_paper_method": None,
        "paper_value_kg": PAPER_DLCC_KG.get(p.name),
        "runs": {
            k: {"status": r.status, "message": r.message, "payload_kg": r.payload_kg,
                "peak_deviation_m": r.peak_deviation_m if r.completed else None,
                "peak_torque_usage": r.torque_usage.max(axis=0).tolist() if r.completed else None,
                "wall_time_s": r.wall_time_s, "rhs_evaluations": r.n_rhs,
                **({"integration_fallback": r.extras["integration_fallback"]}
                   if "integration_fallback" in r.extras else {})}
            for k, r in study.runs.items() if not k.startswith("exact_search")
        },
        "timing_s": study.timing_s,
    }
    if study.internal is not None:
        out["internal_dynamics"] = plain_json(study.internal)
    if study.exact is not None:
        e = study.exact
        out["exact_dlcc_kg"] = e.payload_kg if e.status != "infeasible_without_load" else 0.0
        out["exact"] = e.to_dict()
        if c.dlcc_as_printed_kg > 0:
            out["exact_over_paper_method"] = {
                "vs_dlcc_kg": e.payload_kg / c.dlcc_as_printed_kg,
                "vs_dlcc_additional_kg": e.payload_kg / c.dlcc_additional_kg,
            }
    return plain_json(out)


def write_result(study: StudyResult, out_dir: Path) -> Path:
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / "result.json"
    write_text_atomic(path, json.dumps(result_dict(study), indent=2) + "\n")
    return path


def _feasible_again(above: list[float] | None) -> str:
    """The summary's note on payloads above the capacity that were feasible again (not the capacity)."""
    if not above:
        return "; heavier payloads feasible again: non-monotone"
    return (f"; feasible again at {len(above)} heavier payload(s), {min(above):.4g} to {max(above):.4g} kg: "
            "not the capacity, which needs every lighter payload feasible")


def _verification_text(check: dict) -> str:
    """A verification run's line: feasible or not, its peaks; a run that did not complete, why."""
    if check.get("message"):
        return f"INFEASIBLE: the run did not complete: {check['message']}"
    return (f"{'feasible' if check['feasible'] else 'INFEASIBLE'}, peak deviation "
            f"{format_number(check['peak_deviation_m'])} m, torque usage "
            + "/".join(format_number(u, ".3f") for u in check["peak_torque_usage"]))


def _binding_text(b: dict | None) -> str:
    if not b:
        return "-"
    where = f"joint {b['joint']}" if b.get("joint") else "tip deviation"
    return f"{b['constraint']} ({where}) at t = {b['time_s']:.3f} s"


def controller_dict(problem) -> dict:
    """The controller of a problem's closed loop: its name and the gains it uses."""
    spec = problem.case.control
    return {"name": spec.type, "gains": module_of(spec.type).gains(problem, spec)}


def summary_table(res: dict) -> str:
    """A human-readable summary of ``result_dict``."""
    rows = [
        ("case", res["case"]),
        ("status", res["status"]),
        ("controller", res["controller"]["name"]),
        ("elements per link", ", ".join(map(str, res["n_elements"]))
         + (f" (reduced to {', '.join(map(str, res['component_modes']))} fixed-interface modes below "
            f"{res['component_cutoff_hz']:g} Hz)" if "component_modes" in res else "")),
        ("initial payload m_e", f"{res['initial_payload_kg']:.3f} kg"),
        ("load coefficient C", f"{format_number(res['load_coefficient'])}"),
        *((("DLCC, eq. 19 as printed (C m_e)", "none: the arm is infeasible without load"),
           ("DLCC, reading (1 + C) m_e", "none"))
          if res["status"] == "infeasible_without_load" else
          (("DLCC, eq. 19 as printed (C m_e)", f"{format_number(res['dlcc_kg'])} kg"),
           ("DLCC, reading (1 + C) m_e", f"{format_number(res['dlcc_additional_kg'])} kg"))),
        ("binding (paper method)", _binding_text(res["binding"])),
    ]
    v = res["verification"]
    if res["status"] == "infeasible_without_load":
        rows.append(("verification", "at 0 kg: the arm violates a constraint without any payload (no DLCC)"))
    elif _float(res["dlcc_kg"]) < 0:
        rows.append(("verification", "at 0 kg: C < 0, the initial load already violates a constraint"))
    for name, check in (("C m_e", v), ("(1 + C) m_e", res["verification_additional"])):
        if check.get("feasible") is not None:
            rows.append((f"verification at {name} ({check['payload_kg']:.4g} kg)", _verification_text(check)))
    if res["exact"] is not None:
        e = res["exact"]
        at_least, binding = capacity_ending(e["status"], _binding_text(e["binding"]), e.get("upper_failure", ""),
                                            json_number(e["upper_kg"]))
        rows.append(("exact DLCC", f"{at_least}{format_number(res['exact_dlcc_kg'])} kg ({e['status']}"
                     + (": feasible up to the search limit, [dlcc] search_max_kg" if at_least else "")
                     + f", {e['simulations']} simulations"
                     + (f" used, {e['unused_simulations']} more run alongside above a failure"
                        if e.get("unused_simulations") else "")
                     + (_feasible_again(e.get("feasible_above_kg")) if e.get("non_monotone") else "") + ")"))
        rows.append(("binding (exact)", binding))
        if res["exact_over_paper_method"]:
            r = res["exact_over_paper_method"]
            rows.append(("exact / paper method", f"{at_least}{r['vs_dlcc_kg']:.3f} (vs C m_e), "
                         f"{at_least}{r['vs_dlcc_additional_kg']:.3f} (vs (1 + C) m_e)"))
    if res.get("paper_value_kg") is not None:
        rows.append(("paper's value", f"{res['paper_value_kg']} kg"))
    idyn = res.get("internal_dynamics")
    if idyn:
        worst = format_number(idyn["max_real_eigenvalue_per_s"], ".3g")
        rows.append(("internal dynamics (m_e)", f"{'GROWING' if idyn['growing'] else 'bounded'}: max Re λ "
                     f"{worst} /s at t = {idyn['time_of_max_s']:.3f} s, "
                     f"amplitude growth {format_number(idyn['growth_ratio'], '.2f')}"))
    rows.append(("wall time", f"{res['timing_s']['total']:.2f} s"))
    width = max(len(k) for k, _ in rows)
    return ("\n".join(f"{k:<{width}}  {v}" for k, v in rows) + "\n"
            + reading_note(res.get("paper_value_kg"), exact=res["exact"] is not None))


#: Where the report explains what a reader of the summaries asks first (docs/reproduction.md sections).
REPORT_POINTER = "docs/reproduction.md"


def reading_note(paper_value_kg: float | None, exact: bool = True) -> str:
    """Two or three lines under a summary: what each DLCC figure is and why it differs from the paper's
    (``exact``: the summary has the exact DLCC; without it, how to get it)."""
    exact_text = ("the exact DLCC the largest payload whose simulation keeps both bounds at every instant (the figure "
                  "to design with)." if exact else "the exact DLCC, the figure to design with, is left out "
                  "(--no-exact): the largest payload whose simulation keeps both bounds at every instant.")
    lines = ["reading it: C m_e is eq. 19 as the paper prints it, (1 + C) m_e the reading that adds the initial load "
             f"back, and {exact_text}"]
    if paper_value_kg is not None:
        lines.append(f"the paper's {paper_value_kg} kg rests on parameters the paper does not give or prints garbled "
                     f"(duration, damping, table readings): {REPORT_POINTER}, \"Can any reading give the published "
                     "numbers?\", searches them all.")
    return "\n".join(lines)


def format_number(x, spec: str = ".4g") -> str:
    """A number of a result dict as text: ``spec``, and the strings plain_json makes of ±inf and NaN as they are."""
    if isinstance(x, str):
        return x
    if x is None:
        return "-"
    return f"{x:{spec}}"


def _float(x) -> float:
    """A number of a result dict (where plain_json writes ±inf and NaN as strings) as a float."""
    return float("nan") if x is None else float(x)
