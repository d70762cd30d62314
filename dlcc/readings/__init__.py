"""Can any reading of the paper's garbled or missing parameters reproduce its published DLCC?

The paper leaves parameters out (durations, elbow branch, initial loads of cases 2–3, the path frame
of case 3) and prints some garbled (Tables 2 and 3 swap the names and the units of the motor rows,
give a "moment of inertia" in kg·m² where a second moment of area in m⁴ is needed, and call the link
masses "mass"). The case files take one reading of each and say so. This module takes *every*
plausible reading at once: a full-factorial grid of the readings in :data:`READINGS`, each design a
complete DLCC study (paper method and exact search), and asks whether any design gives the published
number with the published binding constraint.

A design *matches* when one of its three DLCC figures — eq. 19 as printed (C m_e), the reading
(1 + C) m_e, or the exact capacity — is within :data:`MATCH_TOLERANCE` of the paper's value and the
constraint that binds (torque, and the joint where the paper is unambiguous, or accuracy) for that
figure is the paper's. Whether the binding instant also agrees is reported beside it. The defaults of
the case files are never changed by this search.

The initial load m_e only enters the paper method (eqs. 12, 17, 19), not the definition of the exact
capacity, so a reading marked ``paper_method_only`` is run without the exact search on designs that
have a capacity at its first option (their exact figure is that design's: the search's seeds do include
the initial-load run, so where feasibility is not monotone in the payload another m_e could find another
boundary); it is run with the exact search where the first option failed, and not at all where the arm
is infeasible without load (which no m_e changes).

The package: :mod:`~dlcc.readings.outcomes` (options, readings, outcomes), :mod:`~dlcc.readings.catalogue`
(:data:`READINGS`, per case), :mod:`~dlcc.readings.search` (:func:`search_readings`) and
:mod:`~dlcc.readings.markdown` (the report section).
"""

from dlcc.readings.catalogue import READINGS
from dlcc.readings.markdown import motor_speed_line, readings_markdown
from dlcc.readings.outcomes import (
    FIGURE_LABELS,
    FIGURES,
    MATCH_TOLERANCE,
    WITH_CAPACITY,
    DesignOutcome,
    Option,
    Reading,
    ReadingSearch,
)
from dlcc.readings.search import search_readings

__all__ = ["FIGURES", "FIGURE_LABELS", "MATCH_TOLERANCE", "READINGS", "WITH_CAPACITY", "DesignOutcome", "Option",
           "Reading", "ReadingSearch", "motor_speed_line", "readings_markdown", "search_readings"]
