"""The natural frequencies of a case's arm: the locked-joint arm at the path's start, and each link clamped–free
against Euler–Bernoulli (what ``dlcc modes`` prints)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dlcc.controllers.base import rigid_configuration
from dlcc.problem import Problem
from fem_model.modes import euler_bernoulli_frequencies_hz, link_frequencies_hz, locked_joint_frequencies_hz


@dataclass(frozen=True)
class LinkModes:
    """One link alone, clamped at its joint and free at its tip.

    Attributes
    ----------
    link : int
        1-based.
    n_elements : int
    component_modes : int or None
        Fixed-interface modes kept by the reduction (None: the full mesh).
    fe_hz, euler_bernoulli_hz : ndarray, shape (n,)
        The model's frequencies [Hz] and Euler–Bernoulli's for the same mode numbers.
    """

    link: int
    n_elements: int
    component_modes: int | None
    fe_hz: np.ndarray
    euler_bernoulli_hz: np.ndarray


@dataclass(frozen=True)
class ArmModes:
    """The frequencies of a case's arm with its initial payload.

    Attributes
    ----------
    case : str
    payload_kg : float
    locked_joints_hz : ndarray, shape (n,)
        The arm with base and joints locked in the path's first configuration [Hz].
    links : list of LinkModes
    """

    case: str
    payload_kg: float
    locked_joints_hz: np.ndarray
    links: list[LinkModes]

    def to_dict(self) -> dict:
        """Plain values (``dlcc modes --json``)."""
        return {"case": self.case, "payload_kg": self.payload_kg, "locked_joints_hz": self.locked_joints_hz.tolist(),
                "links_clamped_free": [{"link": lk.link, "n_elements": lk.n_elements,
                                        "component_modes": lk.component_modes, "fe_hz": lk.fe_hz.tolist(),
                                        "euler_bernoulli_hz": lk.euler_bernoulli_hz.tolist()} for lk in self.links]}


def arm_modes(problem: Problem) -> ArmModes:
    """The locked-joint arm's and each clamped–free link's frequencies for ``problem`` (its mesh, its reduction)."""
    arm = problem.arm_with_payload(problem.case.dlcc.initial_payload_kg)
    links = []
    for i, s in enumerate(arm.links):
        fe = link_frequencies_hz(arm, i)
        eb = euler_bernoulli_frequencies_hz(s.length_m, s.mass_per_length_kg_m, s.flexural_rigidity_nm2, len(fe))
        links.append(LinkModes(i + 1, s.n_elements, s.component_modes, fe, eb))
    locked = locked_joint_frequencies_hz(arm, rigid_configuration(problem, arm))
    return ArmModes(problem.name, arm.payload_kg, locked, links)
