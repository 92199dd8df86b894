"""How the train moves: its position and speed over time, and the car body's vertical motion.

The speed is given as a function of position, v(x), linear between the points of a profile
and constant beyond its ends. Between two points dx/dt = v_k + g·(x − x_k) with g = dv/dx,
so x(t) is exact: x = x_k + v_k·(e^{g(t−t_k)} − 1)/g (x_k + v_k·(t − t_k) where g = 0).
Every step's position is evaluated from that closed form at t = n·dt, never accumulated, so
a run cut into chunks of any size passes the same positions.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, eq=False)
class Trajectory:
    """The leading pantograph's x(t) from (start_time, start_x) on: a speed profile v(x) in m/s.

    knots_x (m) increase strictly; knots_v (m/s) are positive; the first knot is start_x.
    """

    start_time: float  # s
    knots_x: np.ndarray  # m
    knots_v: np.ndarray  # m/s
    knots_t: np.ndarray  # s, when the train passes each knot

    @classmethod
    def from_profile(cls, start_x: float, profile_x, profile_v, start_time: float = 0.0) -> Trajectory:
        """The trajectory from ``start_x`` at ``start_time`` under v(x) given at ``profile_x``."""
        px, pv = np.asarray(profile_x, dtype=float), np.asarray(profile_v, dtype=float)
        ahead = px > start_x
        x = np.concatenate([[start_x], px[ahead]])
        v = np.concatenate([[np.interp(start_x, px, pv)], pv[ahead]])
        dx, g = np.diff(x), _gradient(x, v)
        # time per segment, ∫dx/v: log(v1/v0)/g, or dx/v where the speed is constant
        with np.errstate(divide="ignore", invalid="ignore"):
            dt = np.where(g != 0.0, np.log(v[1:] / v[:-1]) / np.where(g != 0.0, g, 1.0), dx / v[:-1])
        return cls(start_time, x, v, start_time + np.concatenate([[0.0], np.cumsum(dt)]))

    @classmethod
    def constant(cls, start_x: float, speed: float, start_time: float = 0.0) -> Trajectory:
        return cls.from_profile(start_x, [start_x], [speed], start_time)

    def _segments(self, t: np.ndarray):
        k = np.clip(np.searchsorted(self.knots_t, t, side="right") - 1, 0, len(self.knots_x) - 1)
        g = np.append(_gradient(self.knots_x, self.knots_v), 0.0)[k]  # constant beyond the last knot
        return k, g, t - self.knots_t[k]

    def position(self, t) -> np.ndarray:
        """x (m) at times ``t`` (s, not before start_time)."""
        t = np.asarray(t, dtype=float)
        if len(self.knots_x) == 1:  # constant speed
            return self.knots_x[0] + self.knots_v[0] * (t - self.knots_t[0])
        k, g, tau = self._segments(t)
        v0 = self.knots_v[k]
        safe = np.where(g != 0.0, g, 1.0)
        return self.knots_x[k] + np.where(g != 0.0, v0 * np.expm1(safe * tau) / safe, v0 * tau)

    def speed(self, t) -> np.ndarray:
        """v (m/s) at times ``t`` (s)."""
        t = np.asarray(t, dtype=float)
        if len(self.knots_x) == 1:
            return np.full(t.shape, self.knots_v[0])
        k, g, tau = self._segments(t)
        return self.knots_v[k] * np.exp(g * tau)

    def time_at(self, x: float) -> float:
        """When the train reaches ``x`` (m, not before the start), s."""
        k = int(np.clip(np.searchsorted(self.knots_x, x, side="right") - 1, 0, len(self.knots_x) - 1))
        g = _gradient(self.knots_x, self.knots_v)[k] if k < len(self.knots_x) - 1 else 0.0
        v0, dx = self.knots_v[k], x - self.knots_x[k]
        return float(self.knots_t[k] + (math.log1p(g * dx / v0) / g if g != 0.0 else dx / v0))


def _gradient(x: np.ndarray, v: np.ndarray) -> np.ndarray:
    """dv/dx of each segment, 1/s."""
    return np.diff(v) / np.diff(x) if len(x) > 1 else np.zeros(0)


def case_trajectory(case) -> Trajectory:
    """A case's trajectory: its constant speed or its speed profile, from its start."""
    run = case.run
    start, _ = case.travel
    if run.speed_profile is None:
        return Trajectory.constant(start, run.speed)
    profile = np.asarray(run.speed_profile, dtype=float)
    return Trajectory.from_profile(start, profile[:, 0], profile[:, 1] / 3.6)


def steps_until(trajectory: Trajectory, end_x: float, dt: float) -> int:
    """Number of steps (the first at t = 0 included) until the train reaches ``end_x``."""
    steps = np.floor(trajectory.time_at(end_x) / dt * (1 + 1e-12))
    return int(min(steps, 1e18)) + 1  # capped: an absurd count is refused by the limits, not overflowed


class BaseMotion:
    """The car body's height z_b(t) under one pantograph and its rate, m and m/s."""

    def __call__(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        raise NotImplementedError


@dataclass(frozen=True)
class Still(BaseMotion):
    """A car body held at ``displacement`` (m) and moving at ``velocity`` (m/s), from the
    moment it is set (the driven input of a co-simulation: held until the next input)."""

    displacement: float = 0.0
    velocity: float = 0.0
    since: float = 0.0  # s

    def __call__(self, t):
        t = np.asarray(t, dtype=float)
        return self.displacement + self.velocity * (t - self.since), np.full(t.shape, self.velocity)


@dataclass(frozen=True)
class Harmonic(BaseMotion):
    """z_b = amplitude·sin(2π·frequency·t + phase)."""

    amplitude: float  # m
    frequency_hz: float  # Hz
    phase_rad: float = 0.0

    def __call__(self, t):
        omega = 2.0 * np.pi * self.frequency_hz
        angle = omega * np.asarray(t, dtype=float) + self.phase_rad
        return self.amplitude * np.sin(angle), self.amplitude * omega * np.cos(angle)


@dataclass(frozen=True, eq=False)
class Table(BaseMotion):
    """z_b linear between the rows of a table (s, m), held at its end values."""

    times: np.ndarray
    values: np.ndarray

    def __call__(self, t):
        t = np.asarray(t, dtype=float)
        slopes = np.append(np.diff(self.values) / np.diff(self.times), 0.0)
        k = np.searchsorted(self.times, t, side="right") - 1
        inside = (k >= 0) & (k < len(self.times) - 1)
        return np.interp(t, self.times, self.values), np.where(inside, slopes[np.clip(k, 0, None)], 0.0)


def base_motion(spec) -> BaseMotion:
    """The base motion of a pantograph's case entry (``None``: a still car body)."""
    if spec is None:
        return Still()
    if spec.table is not None:
        rows = np.asarray(spec.table, dtype=float)
        return Table(rows[:, 0], rows[:, 1])
    return Harmonic(spec.amplitude, spec.frequency_hz, math.radians(spec.phase_deg))
