"""The readings of the paper's open and garbled parameters, per case (the case file's own reading first)."""

from __future__ import annotations

import copy
from collections.abc import Callable
from typing import Any

from dlcc.readings.outcomes import Option, Reading


def _swap_motor_rows(data: dict) -> dict[str, Any]:
    """Trust the units of Tables 2–3 instead of the row names: the "spring constant" row [N·m] is k1
    and the "stall torque" row [N·m·s/rad] is k2, i.e. the case file's k1 and k2 swapped."""
    out: dict[str, Any] = {}
    for i, link in enumerate(data["links"]):
        out[f"links.{i}.motor.stall_torque_nm"] = float(link["motor"]["speed_coefficient_nm_s_rad"])
        out[f"links.{i}.motor.speed_coefficient_nm_s_rad"] = float(link["motor"]["stall_torque_nm"])
    return out


def _masses_per_length(data: dict) -> dict[str, Any]:
    """Read the tables' "mass" m_i as a mass per length [kg/m] (Table 1's quantity) instead of the whole
    link's mass."""
    return {f"links.{i}.mass_per_length_kg_m": float(f"{lk['mass_per_length_kg_m'] * lk['length_m']:.4g}")
            for i, lk in enumerate(data["links"])}


def _base_and_frame(base_x: list[float], circle_on_base: bool, duration_s: float) -> Callable[[dict], dict]:
    """Base path x_b(t) (polynomial, ascending powers), the frame of the circle, and the duration."""

    def overrides(data: dict) -> dict[str, Any]:
        base = {"type": "components", "x": {"type": "polynomial", "coefficients": list(base_x)}, "y": 0.0}
        out: dict[str, Any] = {"path.base": base, "path.duration_s": duration_s}
        if circle_on_base:  # the circle is described relative to the moving base: desired path = circle + base
            out["path.end_effector"] = {"type": "sum", "terms": [copy.deepcopy(data["path"]["end_effector"]), base]}
        return out

    return overrides


def _case3_motions() -> tuple[Option, ...]:
    """"The base moves horizontally with a velocity of V_b = 0.5 t" (x_b = 0.25 t², the case file's) or at
    0.5 m/s (x_b = 0.5 t), and the circle fixed in the plane or carried by the base. A fixed circle is
    out of reach once the base has moved on (from about 3.6 s for x_b = 0.25 t²), so longer motions are
    only searched with the circle on the base."""
    out = []
    for base_x, base_text in (([0.0, 0.0, 0.25], "x_b = 0.25 t²"), ([0.0, 0.5], "x_b = 0.5 t")):
        for t in (2.0, 3.0):
            out.append(Option(f"{base_text}, circle fixed, T = {t:g} s", _base_and_frame(base_x, False, t)))
        for t in (2.0, 4.0, 6.0, 7.0, 8.0, 10.0):
            out.append(Option(f"{base_text}, circle on the base, T = {t:g} s", _base_and_frame(base_x, True, t)))
    return tuple(out)


def _elbow() -> Reading:
    return Reading("elbow branch", (Option("up", {"path.elbow": "up"}), Option("down", {"path.elbow": "down"})))


def _initial_load(values_kg: tuple[float, ...]) -> Reading:
    return Reading("initial load m_e", tuple(Option(f"{m:g} kg", {"dlcc.initial_payload_kg": m}) for m in values_kg),
                   paper_method_only=True)


_MOTOR_ROWS = Reading("motor rows of the table", (Option("by row name", {}), Option("by unit", _swap_motor_rows)))
_MASSES = Reading("table 'mass'", (Option("whole link", {}), Option("per metre", _masses_per_length)))
_SECOND_MOMENT = (Option("I = 5.5e-8 m⁴ (Table 1)", {"links.*.area_moment_m4": 5.5e-8}),
                  Option("I = 5.5e-9 m⁴", {"links.*.area_moment_m4": 5.5e-9}),
                  Option("I = 5.5e-10 m⁴", {"links.*.area_moment_m4": 5.5e-10}))
_INERTIA_TEXT = "'moment of inertia 5.5e-4 kg·m²'"

#: The readings searched per case; each first option is the case file's own reading.
READINGS: dict[str, tuple[Reading, ...]] = {
    "case1": (
        _elbow(),
        # Eq. 1 has no damping; the issue asks for 0–10 %. 15 and 20 % show how far the trend must go.
        Reading("structural damping ratio", tuple(Option(f"ζ = {z:g}", {"links.*.damping_ratio": z})
                                                  for z in (0.0, 0.02, 0.05, 0.10, 0.15, 0.20))),
    ),
    "case2": (
        _MOTOR_ROWS, _MASSES,
        Reading(_INERTIA_TEXT, (*_SECOND_MOMENT, Option("hub 5.5e-4 kg·m², I of Table 1", {
            "links.*.area_moment_m4": 5.5e-8, "links.*.hub_inertia_kg_m2": 5.5e-4}))),
        _elbow(),
        _initial_load((0.5, 0.25, 0.1, 0.02)),
    ),
    # The hub reading of case 2 changes its DLCC by < 0.1 %, so case 3 does not repeat it.
    "case3": (
        _MOTOR_ROWS, _MASSES, Reading(_INERTIA_TEXT, _SECOND_MOMENT),
        Reading("base motion, path frame, duration", _case3_motions()),
        _elbow(),
        _initial_load((0.5, 0.25, 0.1)),
    ),
}


