"""What the reading search works with: options, readings, each design's outcome, the search's result."""

from __future__ import annotations

import copy
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from dlcc.paper import PaperTarget
from dlcc.sweep import set_field

#: Relative distance from the paper's value counted as a match. The paper prints its DLCCs to 2–3 digits
#: from its own one-element-per-link simulation. Our figures move by up to 3 % with the element count
#: (case 1, C m_e: 0.2747 kg at 1 element, 0.2833 kg at 2) and the exact DLCC agrees with MuJoCo within
#: 0.4 % at a converged rod resolution; 10 % is wider than those, so a miss is a difference in the model,
#: not in the numerics.
MATCH_TOLERANCE = 0.10


#: Study statuses that come with a capacity (the initial load may exceed it: the paper's case-2 value is
#: below the 0.5 kg initial load the case file assumes).
WITH_CAPACITY = ("ok", "infeasible_initial_load")

#: The three DLCC figures of a design: (row key, binding prefix, label).
FIGURES = (
    ("dlcc_kg", "", "C m_e (eq. 19 as printed)"),
    ("dlcc_additional_kg", "", "(1 + C) m_e"),
    ("exact_dlcc_kg", "exact_", "exact"),
)
FIGURE_LABELS = {key: label for key, _, label in FIGURES}
EXACT_FIELDS = ("exact_dlcc_kg", "exact_status", "exact_binding_constraint", "exact_binding_joint",
                 "exact_binding_time_s")


@dataclass(frozen=True)
class Option:
    """One reading of one parameter: a label and the case-file fields it sets (``set_field`` paths).

    ``overrides`` is either a mapping or a function of the case dict returning one (for readings derived
    from the case's own values, such as swapping two rows of a table).
    """

    label: str
    overrides: Mapping[str, Any] | Callable[[dict], Mapping[str, Any]]

    def resolve(self, case_data: dict) -> dict[str, Any]:
        over = self.overrides(case_data) if callable(self.overrides) else self.overrides
        return copy.deepcopy(dict(over))


@dataclass(frozen=True)
class Reading:
    """A parameter the paper leaves open and its plausible readings (the case file's is normally first).

    ``paper_method_only``: the reading changes only the paper method's figures (the initial load).
    """

    what: str
    options: tuple[Option, ...]
    paper_method_only: bool = False


@dataclass(frozen=True)
class DesignOutcome:
    """One combination of readings and its DLCC study."""

    labels: tuple[str, ...]  # one per reading, in the order of the search's readings
    status: str
    message: str
    figures_kg: dict[str, float | None]  # FIGURES key -> value (exact: None unless the search found it)
    bindings: dict[str, str]  # FIGURES key -> "torque joint 2", "accuracy", "–"
    binding_times_s: dict[str, float | None]  # FIGURES key -> time of the binding instant
    duration_s: float
    matches: tuple[str, ...]  # FIGURES keys that match the paper
    own_exact: bool = True  # False: a paper-method-only variant whose exact figure is that of its first option
    run: str = "exact"  # "exact" (paper method and exact search), "paper method", "not run"

    def instant_agrees(self, key: str, target: PaperTarget) -> bool | None:
        """Whether the binding instant of figure ``key`` is where the paper says (None: the paper does not say)."""
        t = self.binding_times_s.get(key)
        if target.instant is None or t is None:
            return None
        lo, hi = target.instant
        return lo * self.duration_s <= t <= hi * self.duration_s


@dataclass(frozen=True)
class ReadingSearch:
    """Result of :func:`search_readings` for one case."""

    case: str
    target: PaperTarget
    readings: tuple[Reading, ...]
    designs: tuple[DesignOutcome, ...]
    first_is_case_file: bool  # the first options together reproduce the case file
    status: str  # "matched" | "not_matched"
    wall_time_s: float

    @property
    def matched(self) -> tuple[DesignOutcome, ...]:
        return tuple(d for d in self.designs if d.matches)

    def describe(self, design: DesignOutcome) -> str:
        """The readings of ``design`` in words: "elbow branch: down; ..."."""
        return "; ".join(f"{r.what}: {lab}" for r, lab in zip(self.readings, design.labels, strict=True))

    def case_data(self, design: DesignOutcome, base_case: dict) -> dict:
        """The case dict of ``design``: ``base_case`` (the dict the search ran on) with its readings applied."""
        options = [next(o for o in r.options if o.label == lab)
                   for r, lab in zip(self.readings, design.labels, strict=True)]
        return apply_options(base_case, options)

    def closest(self, key: str, same_binding: bool = False) -> DesignOutcome | None:
        """The design whose figure ``key`` is nearest the paper's value (optionally with its binding)."""
        pool = [d for d in self.designs if d.status in WITH_CAPACITY and positive(d.figures_kg.get(key))
                and (d.own_exact or key != "exact_dlcc_kg")
                and (not same_binding or binding_matches(d.bindings[key], self.target))]
        return min(pool, key=lambda d: abs(d.figures_kg[key] / self.target.dlcc_kg - 1.0), default=None)


def apply_options(base_case: dict, options: tuple[Option, ...] | list[Option]) -> dict:
    """A copy of the case dict ``base_case`` with every option's fields set (each resolved on ``base_case``)."""
    data = copy.deepcopy(base_case)
    for option in options:
        for path, value in option.resolve(base_case).items():
            set_field(data, path, value)
    return data


def positive(v: Any) -> bool:
    """True for a finite number above zero (a DLCC figure that exists)."""
    return isinstance(v, (int, float)) and math.isfinite(v) and v > 0.0


def binding_matches(found: str, target: PaperTarget) -> bool:
    """Whether the binding ``found`` ("torque joint 2", "accuracy") is the paper's; a target without a joint
    accepts the constraint at any joint."""
    return found == target.binding or (target.joint is None and found.split(" joint ")[0] == target.constraint)
