"""Desired joint trajectories ``q_d(t)`` for the active joints, with their derivatives.

A reference is any callable ``ref(t) -> (q_d, qd_d, qdd_d)`` returning three ``(n,)`` arrays
(rad, rad/s, rad/s^2) for the active joints, in the order of ``Baxter.active``. A reference
may also offer ``sample(t) -> (q_d, qd_d, qdd_d)`` for a whole time grid ``t`` (T,) at once,
each (T, n), equal to calling it at every ``t[k]``; the runner then evaluates it once, before
the loop. Two are given
here: :class:`SinusoidReference` (a smooth analytic trajectory, used until the teleoperation
front end provides one) and :class:`SampledReference` (samples on a time grid, e.g. a Kinect
trajectory conditioned to the control rate, linearly interpolated, held at the ends). Both
refuse a time that is not a finite number (``ValueError`` naming ``t``): a NaN time gives no
target, never a NaN one.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from admit_course import checks

__all__ = ["Reference", "SinusoidReference", "SampledReference"]


class Reference(Protocol):
    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]: ...


def _time(t, owner: str) -> float:
    return checks.number(t, f"{owner}: t (s)")


def _times(t, owner: str) -> np.ndarray:
    a = checks.numbers(t, f"{owner}.sample: t", "a 1-D array of times (s)")
    if a.ndim != 1:
        raise checks.ArgumentError(f"{owner}.sample: t must be a 1-D array of times (s), got shape {a.shape}")
    return checks.array(a, a.shape, f"{owner}.sample: t")


@dataclass(frozen=True)
class SinusoidReference:
    """``q_d(t) = offset + amplitude * sin(2 pi t / period + phase)``, joint-wise.

    All four parameters are ``(n,)`` arrays (rad, rad, s, rad). Derivatives are analytic.
    """

    offset: np.ndarray
    amplitude: np.ndarray
    period: np.ndarray
    phase: np.ndarray = field(default=None)  # type: ignore[assignment]

    def __post_init__(self):
        off = np.atleast_1d(np.asarray(self.offset, float))
        n = off.shape[0]
        amp = np.broadcast_to(np.asarray(self.amplitude, float), (n,)).copy()
        per = np.broadcast_to(np.asarray(self.period, float), (n,)).copy()
        ph = np.zeros(n) if self.phase is None else np.broadcast_to(np.asarray(self.phase, float), (n,)).copy()
        if np.any(~np.isfinite(np.r_[off, amp, per, ph])):
            raise ValueError("SinusoidReference parameters must be finite")
        if np.any(per <= 0):
            raise ValueError(f"SinusoidReference period must be > 0, got {per}")
        object.__setattr__(self, "offset", off)
        object.__setattr__(self, "amplitude", amp)
        object.__setattr__(self, "period", per)
        object.__setattr__(self, "phase", ph)

    def __call__(self, t: float):
        t = _time(t, "SinusoidReference")
        w = 2 * np.pi / self.period
        s, c = np.sin(w * t + self.phase), np.cos(w * t + self.phase)
        return self.offset + self.amplitude * s, self.amplitude * w * c, -self.amplitude * w**2 * s

    def sample(self, t: np.ndarray):
        """``(q_d, qd_d, qdd_d)`` at every time of ``t`` (T,), each (T, n)."""
        t = _times(t, "SinusoidReference")[:, None]
        w = 2 * np.pi / self.period
        s, c = np.sin(w * t + self.phase), np.cos(w * t + self.phase)
        return self.offset + self.amplitude * s, self.amplitude * w * c, -self.amplitude * w**2 * s


@dataclass(frozen=True)
class SampledReference:
    """A trajectory given on a time grid: ``t`` (T,), ``q``, ``qd``, ``qdd`` (T, n).

    Linear interpolation between samples; before ``t[0]`` and after ``t[-1]`` the end
    position is held with zero velocity and acceleration (a documented safe behaviour).
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray

    def __post_init__(self):
        t = np.asarray(self.t, float)
        arrays = [np.asarray(a, float) for a in (self.q, self.qd, self.qdd)]
        if t.ndim != 1 or t.size < 2 or not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
            raise ValueError("SampledReference t must be 1-D, finite, strictly increasing, with >= 2 samples")
        for name, a in zip(("q", "qd", "qdd"), arrays):
            if a.ndim != 2 or a.shape[0] != t.size:
                raise ValueError(f"SampledReference {name} must have shape ({t.size}, n), got {a.shape}")
            if not np.all(np.isfinite(a)):
                raise ValueError(f"SampledReference {name} contains non-finite values")
        object.__setattr__(self, "t", t)
        for name, a in zip(("q", "qd", "qdd"), arrays):
            object.__setattr__(self, name, a)

    def __call__(self, t: float):
        t = _time(t, "SampledReference")
        if t < self.t[0]:
            z = np.zeros(self.q.shape[1])
            return self.q[0].copy(), z, z.copy()
        if t > self.t[-1]:
            z = np.zeros(self.q.shape[1])
            return self.q[-1].copy(), z, z.copy()
        if t == self.t[-1]:
            return self.q[-1].copy(), self.qd[-1].copy(), self.qdd[-1].copy()
        i = int(np.searchsorted(self.t, t, side="right")) - 1
        a = (t - self.t[i]) / (self.t[i + 1] - self.t[i])
        lerp = lambda x: (1 - a) * x[i] + a * x[i + 1]  # noqa: E731
        return lerp(self.q), lerp(self.qd), lerp(self.qdd)

    def sample(self, t: np.ndarray):
        """``(q_d, qd_d, qdd_d)`` at every time of ``t`` (T,), each (T, n): the same
        interpolation and end holding as calling the reference at each time."""
        t = _times(t, "SampledReference")
        inside = (t >= self.t[0]) & (t <= self.t[-1])
        out = []
        for k, x in enumerate((self.q, self.qd, self.qdd)):
            y = np.empty((t.size, x.shape[1]))
            for j in range(x.shape[1]):
                y[:, j] = np.interp(t, self.t, x[:, j])
            if k > 0:  # held ends: zero velocity and acceleration
                y[~inside] = 0.0
            out.append(y)
        return tuple(out)
