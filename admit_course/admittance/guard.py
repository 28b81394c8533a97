"""What a real joint controller does to the reference it is given: limits and a rate bound.

The admittance of eq. (19) bends ``q_d`` by whatever the observer reads, and nothing in the
paper's scheme keeps the result ``q_r`` inside the robot's joint range. A joint driven into its
mechanical stop is pushed back hard; the observer reads that reaction (hundreds of N m) as an
external torque and the admittance turns it into a leap of ``q_r`` of tens of radians, far
outside the joint range: what the printed scheme does on ``e1`` (whose stop is 0.05 rad from the
paper's start). Baxter's own joint
controller refuses positions outside the limits and bounds the joint speed; this guard does the
same to ``q_r``:

    q_r ← clip(q_r, lower + margin, upper − margin)                     (position)
    q_r ← q_r,prev + clip(q_r − q_r,prev, −v_max dt, v_max dt)           (rate)

Where a bound acts, ``q̇_r`` is the guarded sample's backward difference and ``q̈_r = 0``;
elsewhere the admittance's own derivatives pass unchanged. :class:`GuardedAdmittance` wraps any
admittance of the runner's protocol (``reset(q_d)``, ``step(q_d, qd_d, qdd_d, tau_hat)``) and
counts the steps where a bound acted (``limited_steps``, and ``signals()["guard_active"]``).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from admit_course.checks import FLOAT64, number, numbers, same_step, vector

__all__ = ["ReferenceGuard", "GuardedAdmittance"]

_ND, _F64 = np.ndarray, FLOAT64   # for apply's hot path


@dataclass(frozen=True)
class ReferenceGuard:
    """Position limits with a margin and a speed bound for ``q_r``.

    lower, upper : (n,) rad, the joint limits; margin : rad (≥ 0), kept inside them;
    max_speed : (n,) or scalar rad/s (> 0; ``inf`` for no rate bound).
    """

    lower: tuple
    upper: tuple
    margin: float = 0.02
    max_speed: object = np.inf

    def __post_init__(self):
        lo = numbers(self.lower, "ReferenceGuard.lower", error=ValueError)
        hi = numbers(self.upper, "ReferenceGuard.upper", error=ValueError)
        if lo.shape != hi.shape or lo.ndim != 1:
            raise ValueError(f"ReferenceGuard.lower and .upper must be (n,) of one length, got {lo.shape} and {hi.shape}")
        for name, a in (("lower", lo), ("upper", hi)):
            if not np.all(np.isfinite(a)):
                raise ValueError(f"ReferenceGuard.{name} must be finite joint limits (rad), got {a}")
        margin = number(self.margin, "ReferenceGuard.margin", minimum=0.0)
        if np.any(hi - lo <= 2 * margin):
            raise ValueError(f"ReferenceGuard.margin {margin} leaves no room inside the limits {lo} .. {hi}")
        v = numbers(self.max_speed, "ReferenceGuard.max_speed", error=ValueError)
        if v.shape not in ((), lo.shape):
            raise ValueError(f"ReferenceGuard.max_speed must be one number or one per joint ({lo.size}), got shape {v.shape}")
        v = np.broadcast_to(v, lo.shape)
        if np.any(np.isnan(v)) or np.any(v <= 0):
            raise ValueError(f"ReferenceGuard.max_speed must be > 0 (inf: no bound), got {self.max_speed!r}")
        object.__setattr__(self, "lower", tuple(lo.tolist()))
        object.__setattr__(self, "upper", tuple(hi.tolist()))
        object.__setattr__(self, "margin", margin)
        object.__setattr__(self, "max_speed", tuple(v.tolist()))
        # the position bounds as plain floats, for apply's hot path
        object.__setattr__(self, "_lo", [x + self.margin for x in self.lower])
        object.__setattr__(self, "_hi", [x - self.margin for x in self.upper])
        object.__setattr__(self, "_rows", list(zip(self._lo, self._hi, self.max_speed)))
        object.__setattr__(self, "_shape", (len(self.lower),))

    @property
    def n(self) -> int:
        return len(self.lower)

    def _passes(self, q_r, qd_r, qdd_r, q_prev, dt) -> bool:
        """:meth:`apply`'s hot path: ``True`` when no bound acts and every argument is of the
        hot path's kind, so that ``(q_r, q̇_r, q̈_r)`` pass unchanged; ``False``: take :meth:`apply`'s
        full path."""
        # in plain floats: when every joint is inside [lower + margin, upper − margin] and, after
        # the first step, within v_max dt of q_prev, no bound acts and nothing changes. Anything
        # else (NaN, a sequence that is not an (n,) float ndarray, a dt that is not a float > 0,
        # a bound that acts) takes the full path, which checks every argument.
        sh = self._shape
        if not (type(q_r) is _ND and type(qd_r) is _ND and type(qdd_r) is _ND
                and q_r.shape == qd_r.shape == qdd_r.shape == sh and q_r.dtype == _F64 and type(dt) is float
                and dt > 0.0):
            return False
        x = q_r.tolist()
        if q_prev is None:
            prev = x                     # no rate bound at the first step: |x − x| = 0
        elif type(q_prev) is _ND and q_prev.shape == sh and q_prev.dtype == _F64:
            prev = q_prev.tolist()
        else:
            return False
        for xi, (l, h, v), pi in zip(x, self._rows, prev):
            if not (l <= xi <= h and abs(xi - pi) <= v * dt):   # position, rate
                return False
        return True

    def apply(self, q_r, qd_r, qdd_r, q_prev, dt: float):
        """One guarded sample: returns ``(q_r, q̇_r, q̈_r, active)`` with ``active`` (n,) bool
        marking the joints where a bound acted. ``q_prev``: the last guarded ``q_r`` (``None``
        at the first step: no rate bound); ``dt`` (s, > 0) the step.

        Every argument must be finite and of length ``n`` (an ``ArgumentError``, a ``ValueError``,
        names the one that is not). Where no bound acts, ``q̇_r`` and ``q̈_r`` are returned as
        given (the admittance's own values)."""
        if self._passes(q_r, qd_r, qdd_r, q_prev, dt):
            return q_r, qd_r, qdd_r, np.zeros(self._shape, bool)
        n = len(self._lo)
        q_r, qd_r, qdd_r = (vector(x, n, name) for x, name in ((q_r, "q_r"), (qd_r, "qd_r"), (qdd_r, "qdd_r")))
        q_prev = None if q_prev is None else vector(q_prev, n, "q_prev")
        dt = number(dt, "dt", minimum=0.0, exclusive=True)
        lo = np.asarray(self.lower) + self.margin
        hi = np.asarray(self.upper) - self.margin
        q = np.clip(q_r, lo, hi)
        if q_prev is not None:
            step = np.asarray(self.max_speed) * dt
            d = q - q_prev
            # only where the bound acts: q_prev + (q - q_prev) may differ from q by rounding
            q = np.where(np.abs(d) > step, q_prev + np.clip(d, -step, step), q)
        active = q != q_r
        if not active.any():
            return q_r, qd_r, qdd_r, active
        qd = np.where(active, (q - q_prev) / dt if q_prev is not None else 0.0, qd_r)
        qdd = np.where(active, 0.0, qdd_r)
        return q, qd, qdd, active


class GuardedAdmittance:
    """An admittance whose output ``q_r`` passes through a :class:`ReferenceGuard`.

    Same protocol as the admittance it wraps; ``limited_steps`` counts the steps at which the
    guard changed ``q_r`` (any joint). ``dt`` (s) is the step of both: an admittance with a
    ``dt`` of its own must have this one (the runner checks the wrapper's, not the model's).
    """

    def __init__(self, admittance, guard: ReferenceGuard, dt: float):
        if not isinstance(guard, ReferenceGuard):
            raise TypeError(f"guard must be a ReferenceGuard, got {type(guard).__name__}")
        n = getattr(admittance, "n", guard.n)
        if guard.n != n:
            raise ValueError(f"guard has {guard.n} joints, the admittance {n}")
        dt = number(dt, "GuardedAdmittance dt", minimum=0.0, exclusive=True)
        same_step(admittance, dt, "admittance", "GuardedAdmittance", "build both with the plant's dt")
        self.admittance, self.guard, self.dt, self.n = admittance, guard, float(dt), n
        self._idle = np.zeros(n)          # guard_active where no bound acts (never written)
        self._idle.flags.writeable = False
        self.reset(np.zeros(n))

    @property
    def name(self) -> str:
        """What the runner records as the admittance: the model and its guard."""
        return f"{type(self.admittance).__name__} + ReferenceGuard"

    def reset(self, q_d) -> None:
        self.admittance.reset(q_d)
        self._prev = None
        self.limited_steps = 0
        self._active = np.zeros(self.n)

    def step(self, q_d, qd_d, qdd_d, tau_hat):
        q_r, qd_r, qdd_r = self.admittance.step(q_d, qd_d, qdd_d, tau_hat)
        if self.guard._passes(q_r, qd_r, qdd_r, self._prev, self.dt):   # no bound acts: apply's result, sooner
            self._prev = q_r
            self._active = self._idle
            return q_r, qd_r, qdd_r
        q_r, qd_r, qdd_r, active = self.guard.apply(q_r, qd_r, qdd_r, self._prev, self.dt)
        self._prev = q_r
        self._active = active.astype(float)
        if any(active.tolist()):
            self.limited_steps += 1
        return q_r, qd_r, qdd_r

    def signals(self) -> dict[str, np.ndarray]:
        return {"guard_active": self._active}
