"""Which integrator, tolerances and directional-difference increment a run uses (``[simulation]`` and ``"auto"``).

Each controller module names its methods (:mod:`dlcc.controllers`); :func:`integration_method` resolves
``method = "auto"`` on the model a run integrates, :func:`integration_tolerances` the tolerances a case leaves to the
method, and :func:`direction_step_s` the exponential method's increment for w. :mod:`dlcc.simulation` re-exports them.
"""

from __future__ import annotations

from dlcc.controllers import MODULES, feedback_linearization, module_of
from dlcc.exponential import DIRECTION_STEP_S
from fem_model.arm import ArmModel
from fem_model.modes import link_frequencies_hz

#: Each compiled law's controller module (``ControlLaw.kind`` -> its module: ``METHOD``, ``RUNGE_KUTTA``,
#: ``EXPONENTIAL_FROM_HZ``, ``DIRECTION_STEP_S``).
_MODULE_OF_LAW = {m.KIND: m for m in MODULES}

#: Under ``"auto"``, the paper's law runs the exponential method on a model whose fastest clamped–free link mode
#: (:func:`fastest_link_mode_hz`) is at least this [Hz], DOP853 on a softer one
#: (:data:`dlcc.controllers.feedback_linearization.EXPONENTIAL_FROM_HZ`; the PD controllers' limits are theirs).
EXPONENTIAL_FROM_HZ = feedback_linearization.EXPONENTIAL_FROM_HZ


def direction_step_s(law_kind: int) -> float:
    """The exponential method's directional-difference increment [s] for a closed loop under the compiled law
    ``law_kind``: its controller module's ``DIRECTION_STEP_S``, else :data:`dlcc.exponential.DIRECTION_STEP_S`
    (the paper's law's; the joint PD's is 1e-4 s, :mod:`dlcc.controllers.joint_pd`)."""
    return getattr(_MODULE_OF_LAW[law_kind], "DIRECTION_STEP_S", DIRECTION_STEP_S)


def fastest_link_mode_hz(arm: ArmModel) -> float:
    """The highest clamped–free frequency [Hz] of any link's finite-element (or reduced) model, alone."""
    return max(float(link_frequencies_hz(arm, i).max()) for i in range(arm.n_links))


def integration_method(case, control: str = "closed_loop", law_kind: int | None = None,
                       arm: ArmModel | None = None) -> str:
    """The integrator a run of ``case`` under torque source ``control`` uses: ``[simulation] method``, or under
    ``"auto"`` (the default) the controller's for the closed loop (``METHOD`` of its module in
    :mod:`dlcc.controllers`; of the module whose compiled law is ``law_kind`` if given, as for the paper's law that
    the finite-element feed-forward integrates on its model) and DOP853 for the open-loop sources, which no
    controller's gain makes stiff. Where ``arm`` (the model the run integrates) is given, the closed loop's choice
    is made on it: the exponential method where its fastest clamped–free link mode (:func:`fastest_link_mode_hz`)
    is at least the module's ``EXPONENTIAL_FROM_HZ`` (the paper's law: 200 Hz; the joint PD: 1000 Hz; the
    finite-element feed-forward: 0, every model), else the module's ``RUNGE_KUTTA`` pair (DOP853; DOPRI5 for the
    joint PD). Under ``"exprb43"`` the rigid feed-forward (the open loop of ``dlcc compare``) runs
    with DOP853, where the exponential method is both less accurate and slower."""
    method = case.simulation.method
    if method == "exprb43" and control == "rigid_feedforward":
        # the rigid open loop's free joints: exprb43 at rtol 1e-5 put case 1's peak deviation 0.35 % off with 30 %
        # more evaluations than DOP853 at 1e-6, while DOP853 at 1e-5 is within 8e-5 (docs/speed.md)
        return "dop853"
    if method != "auto":
        return method
    if control != "closed_loop":
        return "dop853"
    module = module_of(case.control.type) if law_kind is None else _MODULE_OF_LAW[law_kind]
    if arm is None:
        return module.METHOD
    return "exprb43" if fastest_link_mode_hz(arm) >= module.EXPONENTIAL_FROM_HZ else module.RUNGE_KUTTA


#: The relative tolerance of each method where the case sets none, from the tolerance study of
#: ``benchmarks/bench.py --convergence`` (the case's ``SimulationSpec``): the Runge-Kutta pairs at 1e-6, the
#: exponential method at 1e-5, where it is about as accurate as DOP853 at 1e-6, in 0.44-0.75 of its time.
DEFAULT_RTOL = {"dopri5": 1e-6, "dop853": 1e-6, "exprb43": 1e-5}
#: An unset atol is rtol divided by this (the tolerance study's pairs: coordinates of 1e-4 m and more resolved);
#: with rtol unset too, the method's :data:`DEFAULT_ATOL`, the same figure written exactly.
ATOL_PER_RTOL = 100.0
DEFAULT_ATOL = {"dopri5": 1e-8, "dop853": 1e-8, "exprb43": 1e-7}


def integration_tolerances(case, method: str) -> tuple[float, float]:
    """(rtol, atol) of a run of ``case`` with ``method``: the case's ``[simulation]`` rtol, or the method's
    :data:`DEFAULT_RTOL`; the case's atol, or that rtol / :data:`ATOL_PER_RTOL` (atol in metres and radians, and
    per second: rtol 1e-5 gives atol 1e-7)."""
    sim = case.simulation
    rtol = DEFAULT_RTOL[method] if sim.rtol is None else sim.rtol
    if sim.atol is not None:
        return rtol, sim.atol
    return rtol, DEFAULT_ATOL[method] if sim.rtol is None else rtol / ATOL_PER_RTOL
