"""Why a simulation stopped early, in words that name the case fields behind it.

An adaptive integrator stops a run for one of three reasons (:mod:`dlcc.integrator`): a link tip left the
small-deflection range, the step size vanished (the error estimate could not be met at any step, or the state
stopped being finite), or a segment needed more than the step cap. The first names its link and deflection. The
other two are about time scales: an explicit step follows the fastest motion of the loop, so the message names
the two candidates a case sets and compares the steps taken with what the links alone would need:

* the links' fastest clamped–free mode f (as :func:`dlcc.integration_choice.fastest_link_mode_hz`), from
  ``[[links]]`` ``youngs_modulus_pa``, ``area_moment_m4``, ``mass_per_length_kg_m`` and the element length
  (``n_elements``). Steps of about 1 / (2π f) resolve it (DOP853 is stable on the imaginary axis to h ω = 5.96,
  DOPRI5 to 1.0; docs/speed.md, "What sets the step");
* in a run closed under the case's own controller, that controller's loop, from the ``[control]`` fields the case
  sets: a joint PD's derivative gain on a link root's small inertia gives real eigenvalues far faster than any
  link mode (about −2e5 s⁻¹ on case 2). The open loops and a law given to :func:`dlcc.simulation.simulate` run no
  ``[control]`` gain, and their messages name none.

Where the steps taken are a tenth or less of 1 / (2π f), the links cannot explain them, and the message points at
the controller where there is one. The exponential method exprb43 integrates the linear part of the loop (the link
modes, a PD's gains) exactly, so its message states the time scales without blaming either.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from dlcc.case import Case
from dlcc.integrator import H_MIN_PER_S, STATUS_DIVERGED, STATUS_STEP_TOO_SMALL, StepControl
from fem_model.arm import ArmModel
from fem_model.modes import link_frequencies_hz

#: Steps this fraction of the fastest link mode's 1 / (2π f) or less are not the links' doing.
LINK_STEP_FRACTION = 0.1


@dataclass(frozen=True)
class RunSetting:
    """What a run's failure message names.

    Attributes
    ----------
    case : Case
        The case, whose fields the message names.
    plant : ArmModel
        The model the run integrated.
    method : str
        The integration method.
    options : StepControl
        The step cap and the divergence thresholds the run used.
    case_controller : bool
        Whether the run is closed under the case's own ``[control]`` law.
    method_choice : bool
        Whether ``[simulation] method`` chooses this run's method (not for the rigid feed-forward, which always
        runs DOP853: :func:`dlcc.integration_choice.integration_method`).
    """

    case: Case
    plant: ArmModel
    method: str
    options: StepControl
    case_controller: bool
    method_choice: bool


def failure_message(code: int, y: np.ndarray, t_s: float, segment_s: tuple[float, float], run: RunSetting) -> str:
    """The message of a run the integrator stopped with status ``code`` at ``t_s``.

    Parameters
    ----------
    code : int
        The integrator's status (:data:`dlcc.integrator.STATUS_DIVERGED`, ``STATUS_STEP_TOO_SMALL``, else the step
        cap).
    y : ndarray, shape (n_y,)
        The state where it stopped.
    t_s : float
        The time reached [s].
    segment_s : (float, float)
        The start and end [s] of the segment being integrated, whose steps the cap counts.
    run : RunSetting
    """
    options = run.options
    if code == STATUS_DIVERGED:
        ratio = np.abs(y[options.tip_state_index]) / options.tip_limit_m
        i = int(np.argmax(ratio))
        fraction = run.case.simulation.divergence_deflection_fraction
        return (f"the internal (flexural) dynamics diverged at t = {t_s:.4g} s: link {i + 1} tip "
                f"deflection {y[options.tip_state_index[i]]:.6g} m exceeds {options.tip_limit_m[i]:.4g} m "
                f"([simulation] divergence_deflection_fraction = {fraction:g} of its length), the range of the "
                "small-deflection model")
    if code == STATUS_STEP_TOO_SMALL:
        if not np.all(np.isfinite(y)):
            return f"the simulation diverged at t = {t_s:.4g} s: the state is no longer finite"
        return (f"the simulation diverged at t = {t_s:.4g} s: the step size vanished under method {run.method!r}. "
                + _vanished_step(run, segment_s[1]))
    start_s, _ = segment_s
    step_s = (t_s - start_s) / options.max_steps
    since = f" since t = {start_s:.4g} s (the segment's start)" if start_s > 0.0 else ""
    return (f"the simulation stopped at t = {t_s:.4g} s: more than {options.max_steps} steps{since} under method "
            f"{run.method!r}, {step_s:.2g} s on average. " + _step_cap(run, step_s))


def _links_text(run: RunSetting) -> tuple[str, float]:
    """The fastest link mode with the fields it comes from, and the step [s] that resolves it, 1 / (2π f)."""
    plant = run.plant
    top_hz = [float(link_frequencies_hz(plant, k).max()) for k in range(plant.n_links)]
    i = int(np.argmax(top_hz))
    link, spec, f_hz = run.case.links[i], plant.links[i], top_hz[i]
    text = (f"the links' fastest clamped–free mode is {f_hz:.3g} Hz (link {i + 1}: youngs_modulus_pa = "
            f"{link.youngs_modulus_pa:g}, area_moment_m4 = {link.area_moment_m4:g}, mass_per_length_kg_m = "
            f"{link.mass_per_length_kg_m:g}, n_elements = {spec.n_elements} of "
            f"{spec.length_m / spec.n_elements:.3g} m)")
    return text, 1.0 / (2.0 * math.pi * f_hz)


def _vanished_step(run: RunSetting, until_s: float) -> str:
    links, link_step_s = _links_text(run)
    if link_step_s < H_MIN_PER_S * max(1.0, abs(until_s)):
        return (f"{_capital(links)}: a time scale of {link_step_s:.2g} s, below the smallest step the integrator can "
                "take in double precision; those link fields are the cause")
    control = f"; the controller: {_control_fields(run.case)}" if run.case_controller else ""
    return (f"The fastest time scales of this run: {links}{control}. The error estimate could not be met at any step "
            "from there: check those fields")


def _step_cap(run: RunSetting, step_s: float) -> str:
    links, link_step_s = _links_text(run)
    small = step_s <= LINK_STEP_FRACTION * link_step_s
    if run.method == "exprb43":  # the link modes and a PD's gains are in its exactly integrated linear part
        control = f"; the controller: {_control_fields(run.case)}" if run.case_controller else ""
        return (f"exprb43 integrates the linear part of the loop exactly; the time scales of this run: {links}, which "
                f"steps of about {link_step_s:.2g} s resolve{control}")
    if small and run.case_controller:
        return (f"{_capital(links)}, which steps of about {link_step_s:.2g} s resolve, so the steps follow the "
                f"controller's loop: {_control_fields(run.case)}. Lower its gains")
    if small:
        return (f"{_capital(links)}, which steps of about {link_step_s:.2g} s resolve: the steps are far shorter, and "
                "no [control] gain acts in this run (an open loop, or a law of its own)")
    remedies = []
    if any(s.n_elements > 1 for s in run.plant.links) and all(s.component_modes is None for s in run.plant.links):
        remedies.append("a component cut-off ([simulation] component_cutoff_hz) or fewer elements per link "
                        "([[links]] n_elements)")
    if run.method_choice:
        remedies.append("[simulation] method = \"exprb43\", which integrates the link modes exactly")
    advice = ("use " + " or ".join(remedies)) if remedies else (
        f"path.duration_s = {run.case.path.duration_s:g} s needs more steps of that size than the cap allows")
    return f"The steps follow the links: {links}; {advice}"


def _capital(text: str) -> str:
    return text[0].upper() + text[1:]


def _control_fields(case: Case) -> str:
    """``[control]`` as the case sets it: its type and the fields given."""
    spec = case.control
    given = {k: v for k, v in spec.model_dump(exclude_unset=True).items() if k != "type"}
    fields = ", ".join(f"{k} = {v:g}" if isinstance(v, float) else f"{k} = {v!r}" for k, v in given.items())
    return f"[control] type = {spec.type!r}" + (f", {fields}" if fields else " with its default gains")
