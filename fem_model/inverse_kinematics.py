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

    def sample(self, t: np.ndarray) -> np.ndarray:  # pragma: no cover - interface
        """Reference at the times ``t`` [s], shape (k,): an array of shape (k, 3, N), rows θ_d [rad],
        θ̇_d [rad/s], θ̈_d [rad/s²]."""
        raise NotImplementedError

    def at(self, t: float) -> np.ndarray:
        """Array of shape (3, N): θ_d, θ̇_d, θ̈_d at one time ``t`` [s]."""
        return self.sample(np.array([float(t)]))[0]

    def breakpoints(self) -> tuple[float, ...]:
        return ()


def two_link_ik(
    rel: tuple[float, float, float, float, float, float],
    length1_m: float,
    length2_m: float,
    elbow_sign: float,
    t: float = float("nan"),
    point: tuple[float, float] | None = None,
) -> np.ndarray:
    """Closed-form rigid two-link inverse kinematics with analytic derivatives, at one point.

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
    UnreachablePathError, SingularConfigurationError
        As :func:`two_link_ik_many`.
    """
    points = None if point is None else np.array([[point[0]], [point[1]]], dtype=float)
    return two_link_ik_many(np.array(rel, dtype=float).reshape(6, 1), length1_m, length2_m, elbow_sign,
                            np.array([t], dtype=float), points)[0]


def two_link_ik_many(rel: np.ndarray, length1_m: float, length2_m: float, elbow_sign: float,
                     t_s: np.ndarray, points_m: np.ndarray | None = None) -> np.ndarray:
    """Closed-form rigid two-link inverse kinematics with analytic derivatives, at k points at once.

    θ̇ = J⁻¹ ṙ and θ̈ = J⁻¹ (r̈ − J̇ θ̇), with r the tip relative to the base.

    Parameters
    ----------
    rel : ndarray, shape (6, k)
        Rows rx, ry, ṙx, ṙy, r̈x, r̈y of the tip relative to the base [m, m/s, m/s²].
    length1_m, length2_m : float
        Link lengths [m].
    elbow_sign : float
        Sign of θ2 (+1 or −1), see :data:`ELBOW_SIGN`.
    t_s : ndarray, shape (k,)
        The times [s], for error messages.
    points_m : ndarray, shape (2, k), optional
        Absolute desired points [m], for error messages.

    Returns
    -------
    ndarray, shape (k, 3, 2)
        θ, θ̇, θ̈ of both joints at each point.

    Raises
    ------
    UnreachablePathError
        At the first point farther than L1 + L2 or closer than |L1 − L2|.
    SingularConfigurationError
        At the first point where |sin θ2| < :data:`SINGULAR_SIN_THETA2`.
    """
    rx, ry, vx, vy, ax, ay = rel
    l1, l2 = length1_m, length2_m
    d2 = rx * rx + ry * ry
    c2 = (d2 - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
    s2 = elbow_sign * np.sqrt(np.fmax(0.0, 1.0 - c2 * c2))  # fmax: a NaN point is singular (sin θ2 = 0)
    # a point on the reach's boundary can land a rounding beyond it: that is the singular stretched (folded) arm
    out_of_reach = np.abs(c2) > 1.0 + 1e-12
    bad = out_of_reach | (np.abs(s2) < SINGULAR_SIN_THETA2)
    if bad.any():
        i = int(np.argmax(bad))
        point = None if points_m is None else (float(points_m[0, i]), float(points_m[1, i]))
        where = f"at t = {float(t_s[i]):.4g} s, desired point {_fmt_point(point)}"
        if out_of_reach[i]:
            raise UnreachablePathError(
                f"the end-effector path is out of reach {where}: distance from the base "
                f"{math.sqrt(d2[i]):.4g} m, reachable range [{abs(l1 - l2):.4g}, {l1 + l2:.4g}] m"
            )
        raise SingularConfigurationError(
            f"singular arm configuration {where}: the elbow is "
            f"{'fully stretched' if c2[i] > 0 else 'fully folded'} (|sin θ2| = {abs(s2[i]):.2e} < "
            f"{SINGULAR_SIN_THETA2:g}); joint rates would be unbounded"
        )
    th2 = _atan2(s2, c2)
    th1 = _atan2(ry, rx) - _atan2(l2 * s2, l1 + l2 * c2)
    s1, c1 = np.sin(th1), np.cos(th1)
    s12, c12 = np.sin(th1 + th2), np.cos(th1 + th2)
    j11, j12 = -l1 * s1 - l2 * s12, -l2 * s12
    j21, j22 = l1 * c1 + l2 * c12, l2 * c12
    det = j11 * j22 - j12 * j21  # = l1 l2 sin θ2
    w1 = (j22 * vx - j12 * vy) / det
    w2 = (-j21 * vx + j11 * vy) / det
    w12 = w1 + w2
    bx = ax + l1 * c1 * w1 * w1 + l2 * c12 * w12 * w12  # r̈ − J̇ θ̇
    by = ay + l1 * s1 * w1 * w1 + l2 * s12 * w12 * w12
    out = np.empty((rx.shape[0], 3, 2))
    out[:, 0, 0], out[:, 0, 1] = th1, th2
    out[:, 1, 0], out[:, 1, 1] = w1, w2
    out[:, 2, 0], out[:, 2, 1] = (j22 * bx - j12 * by) / det, (-j21 * bx + j11 * by) / det
    return out


def _atan2(y: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Elementwise atan2 of the C library (``math.atan2``): numpy's vectorized ``arctan2`` differs from it in the
    last bit on some points, and the reference is the same to the bit whichever way it is evaluated."""
    return np.fromiter(map(math.atan2, y.tolist(), x.tolist()), dtype=float, count=y.shape[0])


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

    def sample(self, t: np.ndarray) -> np.ndarray:
        t = np.atleast_1d(np.asarray(t, dtype=float))
        p = self.end_effector.at_times(t)
        return two_link_ik_many(p - self.base.at_times(t), self.length1_m, self.length2_m, self.elbow_sign, t,
                                p[:2])

    def breakpoints(self) -> tuple[float, ...]:
        return tuple(sorted(set(self.base.breakpoints()) | set(self.end_effector.breakpoints())))


@dataclass(frozen=True)
class JointSpaceReference(JointReference):
    """θ_d(t) given directly, one scalar function per joint (any number of links)."""

    joints: tuple[ScalarFunction, ...]

    @property
    def n_joints(self) -> int:  # type: ignore[override]
        return len(self.joints)

    def sample(self, t: np.ndarray) -> np.ndarray:
        t = np.atleast_1d(np.asarray(t, dtype=float))
        return np.stack([f.at_times(t) for f in self.joints], axis=-1).transpose(1, 0, 2)

    def breakpoints(self) -> tuple[float, ...]:
        return tuple(sorted({b for f in self.joints for b in f.breakpoints()}))
