"""The paper's method of the dynamic load carrying capacity: the load coefficients of eqs. 11–19.

Its check (:func:`dlcc.capacity.verify`) and the exact search (:func:`dlcc.capacity.exact_capacity`) are in
:mod:`dlcc.capacity`.

Paper method (section 4), from a no-load run (nl) and a run with the initial
load m_e (e), at each point j of the discretised path:

* accuracy, eq. 11–13:  C_p,j = (R_p − Def_e,j) / (max Def_e − max Def_nl)
* torque, eq. 14–17:    τ_e = τ(m_e) − τ_nl,  τ± = U± − τ_e − τ_nl,
                        C_a,j = min_i τ_a,i / τ_e,i
* eq. 18–19:            C = min_j min(C_p,j, C_a,j),   m_load = C · m_e

Departures from the paper, on purpose:

* Eq. 16 as printed, τ_a = max(τ⁺, τ⁻), always picks τ⁺ (U⁺ > U⁻), which makes
  C_a negative whenever τ_e < 0 although the joint has head-room. We use the
  sign-correct reading: τ_a = τ⁺ where τ_e > 0 and τ⁻ where τ_e < 0 (the load
  pushes the torque towards that bound). The as-printed value is reported too.
* Eq. 12's denominator (eq. 13's peak difference) may be ≤ 0 (the load does
  not increase the peak deviation). The linear extrapolation then sets no
  accuracy limit where the loaded run is within R_p: C_p = +∞ there, flagged in
  the result; where it is already beyond R_p, C_p = −∞ (eq. 12's limit as the
  denominator falls to 0⁺, so C < 0: the initial load violates the bound).
  Likewise eq. 17 where τ_e = 0 (the load does not load that joint there),
  on the head-room to the nearer bound: +∞ within the motor's bounds, −∞
  beyond either (and 0 exactly on one, the limit of 0 / 0⁺).
* Eq. 19 is ambiguous: the derivation of C_a and C_p (head-room divided by the
  effect of one m_e) counts *additional* multiples of m_e, so the total would be
  (1 + C) m_e; as printed, m_load = C m_e is the total. Both are reported.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from dlcc.columns import row_min
from dlcc.errors import CaseFileError, SimulationDivergedError
from dlcc.simulation import SimulationResult


def json_number(value: float | str | None) -> float:
    """A float from JSON, where ±inf and NaN are the strings "inf", "-inf", "nan" (None: NaN)."""
    return float("nan") if value is None else float(value)


@dataclass(frozen=True)
class Binding:
    """Where the capacity is decided."""

    constraint: str  # "torque" | "accuracy"
    joint: int | None  # 1-based joint, None for accuracy
    time_s: float

    def to_dict(self) -> dict:
        return {"constraint": self.constraint, "joint": self.joint, "time_s": self.time_s}

    @classmethod
    def from_dict(cls, data: dict | None) -> Binding | None:
        """The inverse of :meth:`to_dict` (None for None)."""
        if data is None:
            return None
        joint = data.get("joint")
        return cls(str(data["constraint"]), None if joint is None else int(joint), json_number(data["time_s"]))


@dataclass(frozen=True)
class LoadCoefficients:
    """The paper's load coefficients along the path (eqs. 11–18).

    Attributes
    ----------
    t_s : ndarray, shape (m,)
    accuracy : ndarray, shape (m,)
        C_p,j (eq. 12); with eq. 12's denominator ≤ 0, +∞ (no accuracy limit) where the initially loaded run is
        within R_p and −∞ where it is beyond it (module docstring).
    torque : ndarray, shape (m, N)
        C_a per joint, sign-correct eq. 16.
    torque_as_printed : ndarray, shape (m, N)
        C_a per joint with eq. 16 as printed (τ_a = τ⁺).
    combined : ndarray, shape (m,)
        C_j = min(C_p,j, min_i C_a,ij) (eq. 18 before the minimum over j).
    coefficient : float
        C.
    coefficient_as_printed : float
        C with eq. 16 as printed.
    accuracy_denominator_m : float
        max Def_e − max Def_nl of eq. 12.
    accuracy_unbounded : bool
        True when that denominator is ≤ 0.
    binding : Binding
    initial_payload_kg : float
    """

    t_s: np.ndarray = field(repr=False)
    accuracy: np.ndarray = field(repr=False)
    torque: np.ndarray = field(repr=False)
    torque_as_printed: np.ndarray = field(repr=False)
    combined: np.ndarray = field(repr=False)
    coefficient: float
    coefficient_as_printed: float
    accuracy_denominator_m: float
    accuracy_unbounded: bool
    binding: Binding
    initial_payload_kg: float

    @property
    def dlcc_as_printed_kg(self) -> float:
        """Eq. 19 as printed: m_load = C · m_e."""
        return self.coefficient * self.initial_payload_kg

    @property
    def dlcc_total_kg(self) -> float:
        """Reading 'C · m_e is the total payload' (identical to eq. 19 as printed)."""
        return self.coefficient * self.initial_payload_kg

    @property
    def dlcc_additional_kg(self) -> float:
        """Reading 'C · m_e is added to m_e': the total payload (1 + C) m_e."""
        return (1.0 + self.coefficient) * self.initial_payload_kg


def _over_zero(headroom: np.ndarray) -> np.ndarray:
    """The limit of ``headroom / d`` as d falls to 0⁺: +∞ where the head-room is positive, 0 where it is 0 (on the
    bound), −∞ where it is negative (the initially loaded run is already beyond the bound there)."""
    return np.where(headroom > 0.0, np.inf, np.where(headroom < 0.0, -np.inf, 0.0))


def _safe_ratio(num: np.ndarray, den: np.ndarray) -> np.ndarray:
    """``num / den``, and where ``den`` is 0 its limit as it falls to 0⁺ (:func:`_over_zero`)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        out = num / den
    return np.where(den == 0.0, _over_zero(num), out)


def _check_finite(run: SimulationResult, what: str) -> None:
    """Raise if a completed run has a non-finite deviation or torque sample (it would make C NaN, or hide a
    bound): the time of the first such sample."""
    for name, values in (("deviation", run.deviation_norm_m), ("torque", run.torque_nm)):
        bad = ~np.isfinite(values)
        if bad.any():
            i = int(np.argmax(bad.reshape(len(values), -1).any(axis=1)))
            raise SimulationDivergedError(f"the {what} run has a non-finite {name} at t = {run.t_s[i]:.4f} s: "
                                          "no load coefficient can be computed from it")


def load_coefficients(
    no_load: SimulationResult,
    loaded: SimulationResult,
    accuracy_bound_m: float,
    initial_payload_kg: float,
) -> LoadCoefficients:
    """Compute eqs. 11–18 from a no-load and an initially loaded run on the same grid.

    Parameters
    ----------
    no_load, loaded : SimulationResult
        Completed runs without payload and with ``initial_payload_kg``.
    accuracy_bound_m : float
        R_p [m].
    initial_payload_kg : float
        m_e [kg].
    """
    for run, what in ((no_load, "no-load"), (loaded, "initial-load")):
        if not run.completed:
            payload = "" if run is no_load else f" ([dlcc] initial_payload_kg = {initial_payload_kg:g} kg)"
            raise SimulationDivergedError(f"the {what} run{payload} did not complete: {run.message}")
        _check_finite(run, what)
    def_nl = no_load.deviation_norm_m
    def_e = loaded.deviation_norm_m
    denom = float(def_e.max() - def_nl.max())  # eq. 13: the denominator of eq. 12
    unbounded = not denom > 0.0
    headroom_m = accuracy_bound_m - def_e
    # eq. 12; with a denominator ≤ 0 its limit at 0⁺ (module docstring): no limit within R_p, −∞ beyond it
    cp = _over_zero(headroom_m) if unbounded else headroom_m / denom
    tau_nl = no_load.torque_nm
    tau_e = loaded.torque_nm - tau_nl  # torque due to the load
    tau_plus = loaded.upper_bound_nm - tau_e - tau_nl  # eq. 15 (U± from the loaded run's joint rates)
    tau_minus = loaded.lower_bound_nm - tau_e - tau_nl
    # eq. 16, sign-correct reading; where the load does not move the torque (τ_e = 0), the nearer bound's head-room
    tau_a = np.where(tau_e > 0.0, tau_plus, np.where(tau_e < 0.0, tau_minus, np.minimum(tau_plus, -tau_minus)))
    ca = _safe_ratio(tau_a, tau_e)  # eq. 17 per joint
    ca_printed = _safe_ratio(np.maximum(tau_plus, tau_minus), tau_e)  # eq. 16 as printed
    ca_min = row_min(ca)
    combined = np.minimum(cp, ca_min)  # eq. 18
    j = int(np.argmin(combined))
    if combined[j] == np.inf:  # no limit anywhere: eqs. 12 and 17 have nothing to extrapolate
        raise CaseFileError(f"dlcc.initial_payload_kg = {initial_payload_kg:g} kg sets no limit: it does not raise the "
                            "peak deviation (eq. 12's denominator ≤ 0) and changes no joint torque (eq. 17's τ_e = 0), "
                            "so the paper method cannot extrapolate from it; give a payload that loads the arm")
    if ca_min[j] <= cp[j]:
        binding = Binding("torque", int(np.argmin(ca[j])) + 1, float(loaded.t_s[j]))
    else:
        binding = Binding("accuracy", None, float(loaded.t_s[j]))
    return LoadCoefficients(
        t_s=loaded.t_s, accuracy=cp, torque=ca, torque_as_printed=ca_printed, combined=combined,
        coefficient=float(combined[j]),
        coefficient_as_printed=float(np.minimum(cp, row_min(ca_printed)).min()),
        accuracy_denominator_m=denom, accuracy_unbounded=unbounded, binding=binding,
        initial_payload_kg=initial_payload_kg)
