"""Desired joint trajectories from a desired end-effector path (rigid-link inverse kinematics).

The paper (section 3-1) derives θ_d(t) from the desired end-effector path
assuming rigid links; link deflection is what then makes the actual tip
deviate. For two links the inverse kinematics is closed form and its
derivatives are analytic: θ̇_d = J⁻¹ ṙ, θ̈_d = J⁻¹ (r̈ − J̇ θ̇_d), with r the tip
relative to the moving base. Arms with another number of links take their
joint trajectories directly from the case (:class:`JointSpaceReference`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from fem_model.errors import SingularConfigurationError, UnreachablePathError
from fem_model.paths import PlanarPath, ScalarFunction

#: |sin θ2| below this is treated as a singular (stretched or folded) elbow:
#: there θ̇_d ~ ṙ / (L1 L2 sin θ2) and the desired joint rates blow up.
SINGULAR_SIN_THETA2 = 1e-3

#: elbow name → sign of θ2. "up": θ2 < 0, the elbow lies counter-clockwise of
#: the base-to-tip line (above it when the tip is to the right of the base).
ELBOW_SIGN = {"up": -1.0, "down": 1.0}


class JointReference:
    """Desired joint motion θ_d(t), θ̇_d(t), θ̈_d(t)."""

    n_joints: int

    def at(self, t: float) -> np.ndarray:  # pragma: no cover - interface
        """Array of shape (3, N): θ_d [rad], θ̇_d [rad/s], θ̈_d [rad/s²]."""
        raise NotImplementedError

    def breakpoints(self) -> tuple[float, ...]:
        return ()

    def sample(self, t: np.ndarray) -> np.ndarray:
        """Reference at many times, shape (k, 3, N)."""
        return np.array([self.at(float(ti)) for ti in np.atleast_1d(t)])


def two_link_ik(
    rel: tuple[float, float, float, float, float, float],
    length1_m: float,
    length2_m: float,
    elbow_sign: float,
    t: float = float("nan"),
    point: tuple[float, float] | None = None,
) -> np.ndarray:
    """Closed-form rigid two-link inverse kinematics with analytic derivatives.

    Parameters
    ----------
    rel : tuple of 6 floats
        Tip relative to the base: (rx, ry, ṙx, ṙy, r̈x, r̈y) [m, m/s, m/s²].
    length1_m, length2_m : float
        Link lengths [m].
    elbow_sign : float
        Sign of θ2 (+1 or −1), see :data:`ELBOW_SIGN`.
    t : float
        Time [s], only for error messages.
    point : tuple, optional
        Absolute desired point [m], only for error messages.

    Returns
    -------
    ndarray, shape (3, 2)
        Rows θ, θ̇, θ̈.

    Raises
    ------
    UnreachablePathError
        If the point is farther than L1 + L2 or closer than |L1 − L2|.
    SingularConfigurationError
        If |sin θ2| < :data:`SINGULAR_SIN_THETA2`.
    """
    rx, ry, vx, vy, ax, ay = rel
    l1, l2 = length1_m, length2_m
    d2 = rx * rx + ry * ry
    c2 = (d2 - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
    where = f"at t = {t:.4g} s, desired point {_fmt_point(point)}"
    if c2 > 1.0 or c2 < -1.0:
        raise UnreachablePathError(
            f"the end-effector path is out of reach {where}: distance from the base "
            f"{math.sqrt(d2):.4g} m, reachable range [{abs(l1 - l2):.4g}, {l1 + l2:.4g}] m"
        )
    s2 = elbow_sign * math.sqrt(max(0.0, 1.0 - c2 * c2))
    if abs(s2) < SINGULAR_SIN_THETA2:
        raise SingularConfigurationError(
            f"singular arm configuration {where}: the elbow is "
            f"{'fully stretched' if c2 > 0 else 'fully folded'} (|sin θ2| = {abs(s2):.2e} < "
            f"{SINGULAR_SIN_THETA2:g}); joint rates would be unbounded"
        )
    th2 = math.atan2(s2, c2)
    th1 = math.atan2(ry, rx) - math.atan2(l2 * s2, l1 + l2 * c2)
    s1, c1 = math.sin(th1), math.cos(th1)
    s12, c12 = math.sin(th1 + th2), math.cos(th1 + th2)
    j11, j12 = -l1 * s1 - l2 * s12, -l2 * s12
    j21, j22 = l1 * c1 + l2 * c12, l2 * c12
    det = j11 * j22 - j12 * j21  # = l1 l2 sin θ2
    w1 = (j22 * vx - j12 * vy) / det
    w2 = (-j21 * vx + j11 * vy) / det
    w12 = w1 + w2
    bx = ax + l1 * c1 * w1 * w1 + l2 * c12 * w12 * w12  # r̈ − J̇ θ̇
    by = ay + l1 * s1 * w1 * w1 + l2 * s12 * w12 * w12
    return np.array([[th1, th2], [w1, w2],
                     [(j22 * bx - j12 * by) / det, (-j21 * bx + j11 * by) / det]])


def _fmt_point(point: tuple[float, float] | None) -> str:
    return "(unknown)" if point is None else f"({point[0]:.4g}, {point[1]:.4g}) m"


def two_link_forward(theta: np.ndarray, length1_m: float, length2_m: float) -> np.ndarray:
    """Rigid two-link tip position relative to the base [m], shape (..., 2)."""
    theta = np.asarray(theta, dtype=float)
    t1, t12 = theta[..., 0], theta[..., 0] + theta[..., 1]
    return np.stack([length1_m * np.cos(t1) + length2_m * np.cos(t12),
                     length1_m * np.sin(t1) + length2_m * np.sin(t12)], axis=-1)


@dataclass(frozen=True)
class TwoLinkReference(JointReference):
    """θ_d(t) of a two-link arm following ``end_effector`` while the base follows ``base``."""

    base: PlanarPath
    end_effector: PlanarPath
    length1_m: float
    length2_m: float
    elbow_sign: float
    n_joints: int = 2

    def at(self, t: float) -> np.ndarray:
        b = self.base.at(t)
        p = self.end_effector.at(t)
        rel = tuple(pi - bi for pi, bi in zip(p, b))
        return two_link_ik(rel, self.length1_m, self.length2_m, self.elbow_sign, t, (p[0], p[1]))

    def breakpoints(self) -> tuple[float, ...]:
        return tuple(sorted(set(self.base.breakpoints()) | set(self.end_effector.breakpoints())))


@dataclass(frozen=True)
class JointSpaceReference(JointReference):
    """θ_d(t) given directly, one scalar function per joint (any number of links)."""

    joints: tuple[ScalarFunction, ...]

    @property
    def n_joints(self) -> int:  # type: ignore[override]
        return len(self.joints)

    def at(self, t: float) -> np.ndarray:
        return np.array([f.at(t) for f in self.joints]).T

    def breakpoints(self) -> tuple[float, ...]:
        return tuple(sorted({b for f in self.joints for b in f.breakpoints()}))
