"""Prescribed paths in time, built from data (never from ``eval``).

Scalar functions f(t) give (f, ḟ, f̈); planar paths p(t) give
(px, py, vx, vy, ax, ay). All derivatives are analytic. Every path is
evaluated on an array of times at once (:meth:`ScalarFunction.at_times`,
:meth:`PlanarPath.at_times`: numpy, one pass over the grid); :meth:`at` is the
same evaluation at one time.

Speed profiles s(t) give the distance travelled along a segment or an arc:

* ``trapezoidal``: accelerate uniformly for ``accel_fraction``·T, cruise, and
  decelerate for the last ``accel_fraction``·T (paper case 2 with fraction 1/4).
* ``constant_acceleration``: s = D (t/T)², starting from rest (V = a t, paper
  case 2's base); the speed at T is 2D/T.
* ``quintic``: rest-to-rest s = D (10τ³ − 15τ⁴ + 6τ⁵), τ = t/T.

Profiles hold s = D after T (constant acceleration keeps accelerating).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from fem_model.errors import ModelError


def _times(t: np.ndarray | float) -> np.ndarray:
    return np.atleast_1d(np.asarray(t, dtype=float))


def _power(x: np.ndarray, k: int) -> np.ndarray:
    """x**k element by element with the C library's ``pow`` (Python's float power): numpy's integer powers
    differ from it in the last bit, and a path is the same to the bit whichever way it is evaluated."""
    return np.fromiter((v**k for v in x.tolist()), dtype=float, count=x.shape[0])


class ScalarFunction:
    """A function of time with analytic first and second derivatives."""

    def at_times(self, t: np.ndarray) -> np.ndarray:  # pragma: no cover - interface
        """f, ḟ, f̈ at the times ``t`` [s], shape (k,): an array of shape (3, k)."""
        raise NotImplementedError

    def at(self, t: float) -> tuple[float, float, float]:
        """f, ḟ, f̈ at one time ``t`` [s]."""
        f, fd, fdd = self.at_times(_times(t))[:, 0]
        return float(f), float(fd), float(fdd)

    def breakpoints(self) -> tuple[float, ...]:
        """Times where the second derivative may jump."""
        return ()


@dataclass(frozen=True)
class Constant(ScalarFunction):
    value: float

    def at_times(self, t: np.ndarray) -> np.ndarray:
        out = np.zeros((3, t.shape[0]))
        out[0] = self.value
        return out


@dataclass(frozen=True)
class Polynomial(ScalarFunction):
    """f(t) = Σ c_k t^k, coefficients in ascending powers."""

    coefficients: tuple[float, ...]

    def at_times(self, t: np.ndarray) -> np.ndarray:
        f, fd, fdd = np.zeros(t.shape[0]), np.zeros(t.shape[0]), np.zeros(t.shape[0])
        c = self.coefficients
        for k in range(len(c) - 1, -1, -1):  # Horner for f and its derivatives
            fdd = fdd * t + 2.0 * fd
            fd = fd * t + f
            f = f * t + c[k]
        return np.stack([f, fd, fdd])


@dataclass(frozen=True)
class Sinusoid(ScalarFunction):
    """f(t) = offset + amplitude · sin(2π frequency_hz t + phase_rad)."""

    amplitude: float
    frequency_hz: float
    phase_rad: float = 0.0
    offset: float = 0.0

    def at_times(self, t: np.ndarray) -> np.ndarray:
        w = 2.0 * math.pi * self.frequency_hz
        arg = w * t + self.phase_rad
        s, c = np.sin(arg), np.cos(arg)
        a = self.amplitude
        return np.stack([self.offset + a * s, a * w * c, -a * w * w * s])


@dataclass(frozen=True)
class ScalarSum(ScalarFunction):
    terms: tuple[ScalarFunction, ...]

    def at_times(self, t: np.ndarray) -> np.ndarray:
        out = np.zeros((3, t.shape[0]))
        for term in self.terms:
            out += term.at_times(t)
        return out

    def breakpoints(self) -> tuple[float, ...]:
        return tuple(sorted({b for term in self.terms for b in term.breakpoints()}))


@dataclass(frozen=True)
class SpeedProfile(ScalarFunction):
    """Distance s(t) [m] travelled along a path of length ``distance_m`` in ``duration_s``."""

    kind: str
    distance_m: float
    duration_s: float
    accel_fraction: float = 0.25
    start_s: float = 0.0

    def __post_init__(self) -> None:
        if self.kind not in ("trapezoidal", "constant_acceleration", "quintic"):
            raise ModelError(f"unknown speed profile {self.kind!r}")
        if not self.duration_s > 0.0:
            raise ModelError(f"speed profile duration_s must be > 0, got {self.duration_s}")
        if self.kind == "trapezoidal" and not 0.0 < self.accel_fraction <= 0.5:
            raise ModelError(f"accel_fraction must be in (0, 0.5], got {self.accel_fraction}")

    def at_times(self, t: np.ndarray) -> np.ndarray:
        d, big_t = self.distance_m, self.duration_s
        t = t - self.start_s
        out = np.zeros((3, t.shape[0]))  # at rest before the start
        moving = ~(t <= 0.0)  # (a NaN time gives NaN, as in every branch below)
        if self.kind == "constant_acceleration":
            acc = 2.0 * d / big_t**2
            tm = t[moving]
            out[0, moving], out[1, moving], out[2, moving] = 0.5 * acc * tm * tm, acc * tm, acc
            return out
        arrived = t >= big_t
        out[0, arrived] = d
        on = moving & ~arrived
        if self.kind == "quintic":
            tau = t[on] / big_t
            p2, p3, p4, p5 = (_power(tau, k) for k in (2, 3, 4, 5))
            out[0, on] = d * (10 * p3 - 15 * p4 + 6 * p5)
            out[1, on] = d * (30 * p2 - 60 * p3 + 30 * p4) / big_t
            out[2, on] = d * (60 * tau - 180 * p2 + 120 * p3) / big_t**2
            return out
        ta = self.accel_fraction * big_t
        vmax = d / (big_t - ta)
        acc = vmax / ta
        speeding = on & (t < ta)
        cruising = on & ~speeding & (t <= big_t - ta)
        braking = on & ~speeding & ~cruising
        ts, tc, tr = t[speeding], t[cruising], big_t - t[braking]
        out[0, speeding], out[1, speeding], out[2, speeding] = 0.5 * acc * ts * ts, acc * ts, acc
        out[0, cruising], out[1, cruising] = 0.5 * acc * ta * ta + vmax * (tc - ta), vmax
        out[0, braking], out[1, braking], out[2, braking] = d - 0.5 * acc * tr * tr, acc * tr, -acc
        return out

    def breakpoints(self) -> tuple[float, ...]:
        t0, big_t = self.start_s, self.duration_s
        if self.kind == "trapezoidal":
            ta = self.accel_fraction * big_t
            return (t0, t0 + ta, t0 + big_t - ta, t0 + big_t)
        if self.kind == "quintic":
            return (t0, t0 + big_t)
        return (t0,)


class PlanarPath:
    """A path p(t) in the plane."""

    def at_times(self, t: np.ndarray) -> np.ndarray:  # pragma: no cover - interface
        """Rows px, py, vx, vy, ax, ay [m, m/s, m/s²] at the times ``t`` [s], shape (k,): shape (6, k)."""
        raise NotImplementedError

    def at(self, t: float) -> tuple[float, float, float, float, float, float]:
        """px, py, vx, vy, ax, ay at one time ``t`` [s]."""
        return tuple(float(v) for v in self.at_times(_times(t))[:, 0])  # type: ignore[return-value]

    def breakpoints(self) -> tuple[float, ...]:
        return ()

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Positions, velocities and accelerations at times ``t``, each shape (k, 2)."""
        out = self.at_times(_times(t)).T
        return out[:, 0:2], out[:, 2:4], out[:, 4:6]


@dataclass(frozen=True)
class Components(PlanarPath):
    """p(t) = (x(t), y(t)) from two scalar functions."""

    x: ScalarFunction
    y: ScalarFunction

    def at_times(self, t: np.ndarray) -> np.ndarray:
        x, y = self.x.at_times(t), self.y.at_times(t)
        return np.stack([x[0], y[0], x[1], y[1], x[2], y[2]])

    def breakpoints(self) -> tuple[float, ...]:
        return tuple(sorted(set(self.x.breakpoints()) | set(self.y.breakpoints())))


@dataclass(frozen=True)
class Segment(PlanarPath):
    """Straight segment from ``start`` to ``end`` [m] with a speed profile."""

    start: tuple[float, float]
    end: tuple[float, float]
    profile: SpeedProfile

    def at_times(self, t: np.ndarray) -> np.ndarray:
        dx, dy = self.end[0] - self.start[0], self.end[1] - self.start[1]
        length = math.hypot(dx, dy)
        ux, uy = (dx / length, dy / length) if length > 0.0 else (0.0, 0.0)
        s, sd, sdd = self.profile.at_times(t)
        return np.stack([self.start[0] + ux * s, self.start[1] + uy * s, ux * sd, uy * sd, ux * sdd, uy * sdd])

    def breakpoints(self) -> tuple[float, ...]:
        return self.profile.breakpoints()


@dataclass(frozen=True)
class Arc(PlanarPath):
    """Circular arc about ``center`` [m] of ``radius_m``, from ``start_angle_rad``.

    The arc length travelled is the profile's s(t); a negative ``direction``
    turns clockwise. ``profile.distance_m`` = radius · |sweep|.
    """

    center: tuple[float, float]
    radius_m: float
    start_angle_rad: float
    direction: float
    profile: SpeedProfile

    def at_times(self, t: np.ndarray) -> np.ndarray:
        s, sd, sdd = self.profile.at_times(t)
        r = self.radius_m
        ang = self.start_angle_rad + self.direction * s / r
        w = self.direction * sd / r
        wd = self.direction * sdd / r
        c, sn = np.cos(ang), np.sin(ang)
        return np.stack([self.center[0] + r * c, self.center[1] + r * sn,
                         -r * sn * w, r * c * w,
                         -r * c * w * w - r * sn * wd, -r * sn * w * w + r * c * wd])

    def breakpoints(self) -> tuple[float, ...]:
        return self.profile.breakpoints()


@dataclass(frozen=True)
class PlanarSum(PlanarPath):
    """Sum of planar paths (for example an offset added to a moving point)."""

    terms: tuple[PlanarPath, ...]

    def at_times(self, t: np.ndarray) -> np.ndarray:
        out = np.zeros((6, t.shape[0]))
        for term in self.terms:
            out += term.at_times(t)
        return out

    def breakpoints(self) -> tuple[float, ...]:
        return tuple(sorted({b for term in self.terms for b in term.breakpoints()}))
