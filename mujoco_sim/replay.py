"""Replaying MuJoCo runs from a run log: the engine-specific half of :mod:`dlcc.log`.

:mod:`dlcc.log` reads logs of any source and re-runs analytic runs itself; the runs a log records
as ``mujoco`` are re-run here, with the MuJoCo settings and torque source the log recorded, and a
``dlcc validate`` summary is formatted here too. :func:`resimulate` is :func:`dlcc.log.replay.resimulate`
with this engine plugged in.
"""

from __future__ import annotations

from dataclasses import fields

from dlcc.log.reader import LogContents
from dlcc.log.replay import resimulate as resimulate_any
from dlcc.problem import Problem
from dlcc.simulation import SimulationResult, simulate
from mujoco_sim.mjcf import MujocoSettings
from mujoco_sim.simulate import simulate_mujoco
from mujoco_sim.validate import summary_table


def logged_settings(log: LogContents) -> MujocoSettings:
    """The MuJoCo settings recorded in a log's ``settings`` metadata (``mujoco.<field>``), defaults elsewhere."""
    recorded = log.metadata.get("settings", {})
    kw = {}
    for f in fields(MujocoSettings):
        value = recorded.get(f"mujoco.{f.name}")
        if value is not None:
            kw[f.name] = (int(value) if f.type in (int, "int") else str(value) if f.type in (str, "str")
                          else float(value))
    return MujocoSettings(**kw)


def resimulate_run(log: LogContents, problem: Problem, payload_kg: float, meta: dict) -> SimulationResult:
    """Re-run one logged MuJoCo run (its ``run/<label>`` metadata ``meta``) with the recorded settings and control."""
    control = meta.get("control", "mujoco_closed_loop").removeprefix("mujoco_")
    source = simulate(problem, payload_kg) if control == "torque_replay" else None
    return simulate_mujoco(problem, payload_kg, logged_settings(log), control=control, torque_source=source)


#: Engine name → re-runner, for :func:`dlcc.log.replay.resimulate`.
RESIMULATORS = {"mujoco": resimulate_run}

#: The summary a ``dlcc validate`` log records, recognised by a key only it has → its formatter.
SUMMARY_FORMATTERS = {"first_clamped_frequency_hz": summary_table}


def resimulate(log: LogContents) -> dict[str, dict[str, float]]:
    """:func:`dlcc.log.replay.resimulate` with MuJoCo runs re-run on MuJoCo."""
    return resimulate_any(log, RESIMULATORS)
