"""Simulations shared between the studies of designs whose arms move alike.

The motors (eq. 14's k1 and k2) and the accuracy bound R_p only judge a run: they enter neither the dynamics nor a
controller, and nor does the initial load m_e under the paper's law (it only enters eqs. 12, 17 and 19; the drive
laws tune their gains for it). Two designs that differ in nothing else (a motor-sizing sweep, the reading search's
two readings of the motor table, or its initial loads) have the same motion at every payload, so a run of one is a
run of the other once its bounds U± are recomputed (:func:`dlcc.simulation.with_motor_bounds`). The no-load runs
are always shared, and the initially loaded ones unless m_e differs; the verification runs and the exact search's
are shared where the payloads coincide (where accuracy binds, C does not depend on the motors).

:func:`motion_key` says which designs move alike; :class:`SharedRuns` is a study's ``simulator`` that runs each
(motion, payload) once. Shared runs are bit for bit the runs a fresh simulation gives (tested).
"""

from __future__ import annotations

import json
import threading
from collections import OrderedDict

from dlcc.case import Case
from dlcc.controllers import module_of
from dlcc.problem import Problem
from dlcc.simulation import RunStatus, SimulationResult, simulate, stopped_at_first_violation, with_motor_bounds

#: Fields of ``[dlcc]`` that only judge a run (the accuracy bound, the exact search's settings). Not among them:
#: ``payload_gyration_radius_m``, which is part of the arm, and ``initial_payload_kg``, which sets the gains of
#: the drive controllers (``dlcc.controllers.joint_pd``) and only judges under the others
#: (``USES_INITIAL_PAYLOAD`` of the controller's module: the paper's law).
JUDGING_DLCC_FIELDS = ("accuracy_bound_m", "search_tolerance_kg", "search_max_kg", "search_scan_points")


def case_motion_key(case: Case) -> str:
    """The part of :func:`motion_key` that comes from the case: equal for two cases whose problems, built without
    overrides, move alike."""
    data = case.model_dump(mode="json")
    data.pop("name", None)
    data.pop("description", None)
    for link in data["links"]:
        link.pop("motor", None)
    for name in JUDGING_DLCC_FIELDS:
        data["dlcc"].pop(name, None)
    if not module_of(case.control.type).USES_INITIAL_PAYLOAD:  # m_e only enters the paper method (eqs. 12, 17, 19)
        data["dlcc"].pop("initial_payload_kg", None)
    return json.dumps(data, sort_keys=True)


def motion_key(problem: Problem) -> str:
    """What a simulation of ``problem`` depends on, as canonical JSON: its case without the name, description,
    motors and :data:`JUDGING_DLCC_FIELDS`, and the element counts and component cut-off it was built with
    (:func:`dlcc.problem.build_problem` may override the case's). Equal keys: equal runs at every payload, up to
    the bounds U±."""
    built = {"n_elements": [lk.n_elements for lk in problem.arm.links],
             "component_cutoff_hz": problem.component_cutoff_hz}
    return json.dumps(built, sort_keys=True) + case_motion_key(problem.case)


#: Memory kept by one :class:`SharedRuns` for the runs it may hand out again; the oldest go first beyond it.
DEFAULT_BUDGET_BYTES = 256 * 2**20


class SharedRuns:
    """A study's ``simulator`` (:func:`dlcc.study.run_study`) that simulates each (motion, payload) once.

    Closed loop under the case's controller only (``run_study``'s default control). A run handed out again
    keeps the wall time of its simulation. Kept runs are bounded by ``budget_bytes`` (their arrays), least
    recently used out first. Thread-safe: a study's batch may call it from several threads (two calls for the
    same run at once may both simulate it; the first kept is handed out from then on).

    Attributes
    ----------
    simulated, shared : int
        Runs simulated, and runs handed out again (judged by another design's motors).
    """

    def __init__(self, budget_bytes: int = DEFAULT_BUDGET_BYTES) -> None:
        self._runs: OrderedDict[tuple[str, float], tuple[SimulationResult, int]] = OrderedDict()
        self._budget_bytes = budget_bytes
        self._bytes = 0
        self._lock = threading.Lock()
        self.simulated = 0
        self.shared = 0

    def __call__(self, problem: Problem, payload_kg: float, stop_at_violation: bool = False) -> SimulationResult:
        """The run of ``problem`` at ``payload_kg``, simulated or handed out again (``stop_at_violation``: as
        :func:`dlcc.simulation.simulate`'s, judged by ``problem``'s motors and accuracy bound).

        A kept run stopped after its first violation under another design's bounds serves only a run that also
        stops, and only where it holds the end of this design's first violation; otherwise the run is simulated
        again.
        """
        key = (motion_key(problem), float(payload_kg))
        with self._lock:
            kept = self._runs.get(key)
        if kept is not None:
            run = kept[0]
            if stop_at_violation:
                served = stopped_at_first_violation(run, problem)
            else:  # a whole run is wanted: a stopped one cannot serve
                served = None if run.status == RunStatus.STOPPED_INFEASIBLE else with_motor_bounds(run, problem)
            if served is not None:
                with self._lock:
                    if key in self._runs:
                        self._runs.move_to_end(key)
                    self.shared += 1
                return served
        run = simulate(problem, payload_kg, stop_at_violation=stop_at_violation)
        size = sum(v.nbytes for v in vars(run).values() if hasattr(v, "nbytes"))
        with self._lock:
            self.simulated += 1
            old = self._runs.get(key)
            if old is None or (old[0].status == RunStatus.STOPPED_INFEASIBLE and len(run.t_s) > len(old[0].t_s)):
                if old is not None:  # the longer run serves every design the shorter one did
                    self._bytes -= old[1]
                self._runs[key] = (run, size)
                self._bytes += size
            while self._bytes > self._budget_bytes and len(self._runs) > 1:
                _, (_, evicted) = self._runs.popitem(last=False)
                self._bytes -= evicted
        return run

    def stopping(self, problem: Problem, payload_kg: float) -> SimulationResult:
        """The run of ``problem`` at ``payload_kg`` ended after its first violation: an exact search's
        ``search_simulator`` (:func:`dlcc.study.run_study`)."""
        return self(problem, payload_kg, stop_at_violation=True)
