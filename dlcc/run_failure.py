"""Why a simulation stopped early, in words that name the case fields behind it.

An adaptive integrator stops a run for one of three reasons (:mod:`dlcc.integrator`): a link tip left the
small-deflection range, the step size vanished (the error estimate could not be met at any step, or the state
stopped being finite), or the run needed more than its step cap. The first names its link and deflection. The
other two are about time scales: an explicit step follows the fastest motion of the closed loop, so the
message names the two candidates a case sets and compares the steps taken with what the links alone would need:

* the links' fastest clamped–free mode f (:func:`dlcc.integration_choice.fastest_link_mode_hz`), from
  ``[[links]]`` ``youngs_modulus_pa``, ``area_moment_m4``, ``mass_per_length_kg_m`` and the element length.
  Steps of about 1 / (2π f) resolve it (DOP853 is stable on the imaginary axis to h ω = 5.96, DOPRI5 to
  1.0; docs/speed.md, "What sets the step");
* the controller's own loop, from the ``[control]`` fields the case sets: a joint PD's derivative gain on a
  link root's small inertia gives real eigenvalues far faster than any link mode (about −2e5 s⁻¹ on case 2).

Where the steps taken are a tenth or less of 1 / (2π f), the links cannot explain them and the message points at
the controller; otherwise at the links.
"""

from __future__ import annotations

import math

import numpy as np

from dlcc.integration_choice import fastest_link_mode_hz
from dlcc.integrator import STATUS_DIVERGED, STATUS_STEP_TOO_SMALL, StepControl
from fem_model.arm import ArmModel
from fem_model.modes import link_frequencies_hz

#: Steps this fraction of the fastest link mode's 1 / (2π f) or less are not the links' doing.
LINK_STEP_FRACTION = 0.1
#: The integrators' smallest step per second of the path's end time (``h_min`` of :mod:`dlcc.integrator`).
SMALLEST_STEP_S = 1e-14


def failure_message(code: int, y: np.ndarray, t_s: float, since_s: float, case, plant: ArmModel, method: str,
                    options: StepControl) -> str:
    """The message of a run the integrator stopped with status ``code`` at ``t_s``.

    Parameters
    ----------
    code : int
        The integrator's status (:data:`dlcc.integrator.STATUS_DIVERGED`, ``STATUS_STEP_TOO_SMALL``, else the step
        cap).
    y : ndarray, shape (n_y,)
        The state where it stopped.
    t_s, since_s : float
        The time reached [s] and the start of the segment whose steps were counted [s].
    case : Case
        The case, whose fields the message names.
    plant : ArmModel
        The model the run integrated.
    method : str
        The integration method.
    options : StepControl
        The step cap and the divergence thresholds the run used.
    """
    if code == STATUS_DIVERGED:
        ratio = np.abs(y[options.tip_state_index]) / options.tip_limit_m
        i = int(np.argmax(ratio))
        return (f"the internal (flexural) dynamics diverged at t = {t_s:.4g} s: link {i + 1} tip "
                f"deflection {y[options.tip_state_index[i]]:.4g} m exceeds {options.tip_limit_m[i]:.4g} m, the range "
                "of the small-deflection model")
    if code == STATUS_STEP_TOO_SMALL:
        if not np.all(np.isfinite(y)):
            return f"the simulation diverged at t = {t_s:.4g} s: the state is no longer finite"
        return (f"the simulation diverged at t = {t_s:.4g} s: the step size vanished under method {method!r}. "
                + _time_scales(case, plant, None, method))
    step_s = (t_s - since_s) / options.max_steps
    return (f"the simulation stopped at t = {t_s:.4g} s: more than {options.max_steps} steps under method "
            f"{method!r}, {step_s:.2g} s on average. " + _time_scales(case, plant, step_s, method))


def _time_scales(case, plant: ArmModel, step_s: float | None, method: str) -> str:
    """What sets the step: the fastest link mode with its fields, and the controller's fields (module docstring)."""
    f_hz = fastest_link_mode_hz(plant)
    i = max(range(plant.n_links), key=lambda k: float(link_frequencies_hz(plant, k).max()))
    link, spec = case.links[i], plant.links[i]
    links = (f"the links' fastest clamped–free mode is {f_hz:.3g} Hz (link {i + 1}: youngs_modulus_pa = "
             f"{link.youngs_modulus_pa:g}, area_moment_m4 = {link.area_moment_m4:g}, mass_per_length_kg_m = "
             f"{link.mass_per_length_kg_m:g}, {spec.n_elements} element(s) of {spec.length_m / spec.n_elements:.3g} m)")
    link_step_s = 1.0 / (2.0 * math.pi * f_hz)
    control = _control_fields(case)
    if step_s is None:
        if link_step_s < SMALLEST_STEP_S * max(1.0, case.path.duration_s):
            return (f"{links[0].upper()}{links[1:]}: a time scale of {link_step_s:.2g} s, below the smallest step "
                    "the integrator can take in double precision; those link fields are the cause")
        return (f"The fastest time scales of this run: {links}; the controller: {control}. The error estimate could "
                "not be met at any step from there: check those fields")
    if step_s <= LINK_STEP_FRACTION * link_step_s:
        return (f"{links[0].upper()}{links[1:]}, which steps of about {link_step_s:.2g} s resolve, so the steps "
                f"follow the controller's loop: {control}. Lower its gains")
    remedies = []
    if any(s.n_elements > 1 for s in plant.links) and not any(s.component_modes is not None for s in plant.links):
        remedies.append("a component cut-off ([simulation] component_cutoff_hz) or fewer elements per link")
    if method != "exprb43":
        remedies.append("[simulation] method = \"exprb43\", which integrates the link modes exactly")
    return (f"The steps follow the links: {links}; "
            + (" or ".join(remedies) if remedies else
               f"path.duration_s = {case.path.duration_s:g} s needs more steps of that size than the cap"))


def _control_fields(case) -> str:
    """``[control]`` as the case sets it: its type and the fields given."""
    spec = case.control
    given = {k: v for k, v in spec.model_dump(exclude_unset=True).items() if k != "type"}
    fields = ", ".join(f"{k} = {v:g}" if isinstance(v, float) else f"{k} = {v!r}" for k, v in given.items())
    return f"[control] type = {spec.type!r}" + (f", {fields}" if fields else " with its default gains")
