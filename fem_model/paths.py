"""Prescribed paths in time, built from data (never from ``eval``).

Scalar functions f(t) return (f, ḟ, f̈); planar paths p(t) return
(px, py, vx, vy, ax, ay). All derivatives are analytic. Evaluation works on
plain floats (the ODE right-hand side calls it at every stage) and, through
:meth:`sample`, on arrays of times.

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


class ScalarFunction:
    """A function of time with analytic first and second derivatives."""

    def at(self, t: float) -> tuple[float, float, float]:  # pragma: no cover - interface
        raise NotImplementedError

    def breakpoints(self) -> tuple[float, ...]:
        """Times where the second derivative may jump."""
        return ()


@dataclass(frozen=True)
class Constant(ScalarFunction):
    value: float

    def at(self, t: float) -> tuple[float, float, float]:
        return self.value, 0.0, 0.0


@dataclass(frozen=True)
class Polynomial(ScalarFunction):
    """f(t) = Σ c_k t^k, coefficients in ascending powers."""

    coefficients: tuple[float, ...]

    def at(self, t: float) -> tuple[float, float, float]:
        f = fd = fdd = 0.0
        c = self.coefficients
        for k in range(len(c) - 1, -1, -1):  # Horner for f and its derivatives
            fdd = fdd * t + 2.0 * fd
            fd = fd * t + f
            f = f * t + c[k]
        return f, fd, fdd


@dataclass(frozen=True)
class Sinusoid(ScalarFunction):
    """f(t) = offset + amplitude · sin(2π frequency_hz t + phase_rad)."""

    amplitude: float
    frequency_hz: float
    phase_rad: float = 0.0
    offset: float = 0.0

    def at(self, t: float) -> tuple[float, float, float]:
        w = 2.0 * math.pi * self.frequency_hz
        arg = w * t + self.phase_rad
        s, c = math.sin(arg), math.cos(arg)
        a = self.amplitude
        return self.offset + a * s, a * w * c, -a * w * w * s


@dataclass(frozen=True)
class ScalarSum(ScalarFunction):
    terms: tuple[ScalarFunction, ...]

    def at(self, t: float) -> tuple[float, float, float]:
        f = fd = fdd = 0.0
        for term in self.terms:
            a, b, c = term.at(t)
            f += a
            fd += b
            fdd += c
        return f, fd, fdd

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
            raise ValueError(f"unknown speed profile {self.kind!r}")
        if not self.duration_s > 0.0:
            raise ValueError(f"speed profile duration_s must be > 0, got {self.duration_s}")
        if self.kind == "trapezoidal" and not 0.0 < self.accel_fraction <= 0.5:
            raise ValueError(f"accel_fraction must be in (0, 0.5], got {self.accel_fraction}")

    def at(self, t: float) -> tuple[float, float, float]:
        d, big_t = self.distance_m, self.duration_s
        t = t - self.start_s
        if t <= 0.0:
            return 0.0, 0.0, 0.0
        if self.kind == "constant_acceleration":
            acc = 2.0 * d / big_t**2
            return 0.5 * acc * t * t, acc * t, acc
        if t >= big_t:
            return d, 0.0, 0.0
        if self.kind == "quintic":
            tau = t / big_t
            s = d * (10 * tau**3 - 15 * tau**4 + 6 * tau**5)
            sd = d * (30 * tau**2 - 60 * tau**3 + 30 * tau**4) / big_t
            sdd = d * (60 * tau - 180 * tau**2 + 120 * tau**3) / big_t**2
            return s, sd, sdd
        ta = self.accel_fraction * big_t
        vmax = d / (big_t - ta)
        acc = vmax / ta
        if t < ta:
            return 0.5 * acc * t * t, acc * t, acc
        if t <= big_t - ta:
            return 0.5 * acc * ta * ta + vmax * (t - ta), vmax, 0.0
        tr = big_t - t
        return d - 0.5 * acc * tr * tr, acc * tr, -acc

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

    def at(self, t: float) -> tuple[float, float, float, float, float, float]:  # pragma: no cover
        raise NotImplementedError

    def breakpoints(self) -> tuple[float, ...]:
        return ()

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Positions, velocities and accelerations at times ``t``, each shape (k, 2)."""
        out = np.array([self.at(float(ti)) for ti in np.atleast_1d(t)]).reshape(-1, 6)
        return out[:, 0:2], out[:, 2:4], out[:, 4:6]


@dataclass(frozen=True)
class Components(PlanarPath):
    """p(t) = (x(t), y(t)) from two scalar functions."""

    x: ScalarFunction
    y: ScalarFunction

    def at(self, t: float) -> tuple[float, float, float, float, float, float]:
        x, xd, xdd = self.x.at(t)
        y, yd, ydd = self.y.at(t)
        return x, y, xd, yd, xdd, ydd

    def breakpoints(self) -> tuple[float, ...]:
        return tuple(sorted(set(self.x.breakpoints()) | set(self.y.breakpoints())))


@dataclass(frozen=True)
class Segment(PlanarPath):
    """Straight segment from ``start`` to ``end`` [m] with a speed profile."""

    start: tuple[float, float]
    end: tuple[float, float]
    profile: SpeedProfile

    def at(self, t: float) -> tuple[float, float, float, float, float, float]:
        dx, dy = self.end[0] - self.start[0], self.end[1] - self.start[1]
        length = math.hypot(dx, dy)
        ux, uy = (dx / length, dy / length) if length > 0.0 else (0.0, 0.0)
        s, sd, sdd = self.profile.at(t)
        return (self.start[0] + ux * s, self.start[1] + uy * s, ux * sd, uy * sd, ux * sdd, uy * sdd)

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

    def at(self, t: float) -> tuple[float, float, float, float, float, float]:
        s, sd, sdd = self.profile.at(t)
        r = self.radius_m
        ang = self.start_angle_rad + self.direction * s / r
        w = self.direction * sd / r
        wd = self.direction * sdd / r
        c, sn = math.cos(ang), math.sin(ang)
        return (self.center[0] + r * c, self.center[1] + r * sn,
                -r * sn * w, r * c * w,
                -r * c * w * w - r * sn * wd, -r * sn * w * w + r * c * wd)

    def breakpoints(self) -> tuple[float, ...]:
        return self.profile.breakpoints()


@dataclass(frozen=True)
class PlanarSum(PlanarPath):
    """Sum of planar paths (for example an offset added to a moving point)."""

    terms: tuple[PlanarPath, ...]

    def at(self, t: float) -> tuple[float, float, float, float, float, float]:
        acc = [0.0] * 6
        for term in self.terms:
            for k, v in enumerate(term.at(t)):
                acc[k] += v
        return tuple(acc)  # type: ignore[return-value]

    def breakpoints(self) -> tuple[float, ...]:
        return tuple(sorted({b for term in self.terms for b in term.breakpoints()}))
