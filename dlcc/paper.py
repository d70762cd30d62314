"""What the paper publishes (Korayem & Firouzy), in one place: the values this package is compared with.

Every number here is read off the paper; the code that compares with it cites it from here.
"""

from __future__ import annotations

from dataclasses import dataclass

#: The closed-loop DLCC the paper reports per case study [kg] (sections 5-1 to 5-3).
PAPER_DLCC_KG = {"case1": 1.37, "case2": 0.25, "case3": 0.77}

#: The paper's closed-over-open DLCC ratio (sections 5-2 and 5-3; case 1 has no open-loop value).
PAPER_CLOSED_OVER_OPEN = {"case2": 1.0, "case3": 1.43}

#: The paper's figures 4–26 and the files of ``figures/<case>/`` that show the same quantity.
PAPER_FIGURES = [
    ("4", "case1", "path.png", "desired and actual end-effector path, initial load"),
    ("5, 6", "case1", "torque_joint1.png, torque_joint2.png", "joint torques without and with the initial load, "
     "with U± (our figures add the DLCC runs)"),
    ("7–10", "case1", "flexural.png", "tip deflection and slope of both links (u3, u4, w3, w4)"),
    ("11", "case1", "path.png", "path with the maximum load (our `exact DLCC` and `paper DLCC` curves)"),
    ("12", "case1", "deviation.png", "deviation from the desired path, with the bound"),
    ("13, 14", "case1", "torque_joint1.png, torque_joint2.png", "joint torques with the maximum load"),
    ("15", "case2", "path.png", "case-2 path and base path (no drawing of the arm)"),
    ("16", "case2", "path.png", "path with the initial load"),
    ("17, 18", "case2", "torque_joint1.png, torque_joint2.png", "joint torques without and with the initial load"),
    ("19", "case2", "coefficients.png", "DLCC (load coefficients) along the path"),
    ("20", "case2", "path.png", "path with the maximum load"),
    ("21", "case2", "torque_joint1.png", "first-joint torque with the maximum load"),
    ("22", "case3", "path.png", "case-3 path and base path (no drawing of the arm)"),
    ("23", "case3", "coefficients.png", "DLCC (load coefficients) along the path"),
    ("24, 25", "case3", "joints.png", "joint angles"),
    ("26", "case3", "path.png, deviation.png", "desired and actual path; deviation against the 50 mm bound"),
]

#: What the paper reports (closed loop), sections 5-1 to 5-3.
PAPER_FINDINGS = {
    "case1": "1.37 kg, torque-bound (joint 1 near t = 0.5 s)",
    "case2": "0.25 kg, torque-bound (joint 2 at the end); same as open loop",
    "case3": "0.77 kg, accuracy-bound (jumps near t = 0.45 s and 1.4 s); 43 % above open loop",
}


@dataclass(frozen=True)
class PaperTarget:
    """What the paper reports for one case (closed loop).

    Attributes
    ----------
    dlcc_kg : float
    constraint : str
        "torque" or "accuracy".
    joint : int or None
        Binding joint (1-based) where the paper is unambiguous, else None (any joint).
    instant : (float, float) or None
        Where the binding instant lies, as fractions of the motion's duration, if the paper says.
    said : str
        The paper's words on the binding.
    """

    dlcc_kg: float
    constraint: str
    joint: int | None
    instant: tuple[float, float] | None
    said: str

    @property
    def binding(self) -> str:
        return self.constraint + (f" joint {self.joint}" if self.joint else "")


PAPER_TARGETS: dict[str, PaperTarget] = {
    "case1": PaperTarget(PAPER_DLCC_KG["case1"], "torque", 1, (0.2, 0.3),
                         "first-joint torque at its bound near t = 0.5 s (of 2 s)"),
    # Section 5-2 says both "Fig. 21 shows the torque of the first joint actuator" and "the torque of the
    # second actuator has taken its maximum allowable value" at the end of the motion: the joint is ambiguous.
    "case2": PaperTarget(PAPER_DLCC_KG["case2"], "torque", None, (0.9, 1.0),
                         "an actuator torque (the text names joint 1's figure and joint 2) at the end of the motion"),
    "case3": PaperTarget(PAPER_DLCC_KG["case3"], "accuracy", None, None,
                         "the deviation reaches the 5 cm bound at one point"),
}
