"""What a practitioner does to a sensorless torque estimate before it bends the trajectory.

A momentum observer built on the nominal model (eqs. 13–18) reads *everything* the model
does not explain as external torque: an unknown payload's weight (``−Jᵀ m g`` at the
gripper, plus its inertia when the arm accelerates), joint friction, a joint stop's
reaction. The admittance of eq. (19) then makes the arm yield to its own payload. Three
remedies, each applied to the observer's estimate ``τ̂_ext`` by :class:`CorrectedObserver`:

* **tare** (:class:`Tare`): the mean of ``τ̂_ext`` over a window with no contact is the bias
  ``b``; after the window the estimate is ``τ̂_ext − b``. Until the window has closed the
  corrected estimate is 0 (the admittance is engaged once the tare is known).
* **dead band** (``dead_band``, N m per joint): ``sign(τ̂) max(|τ̂| − δ, 0)``: estimates smaller
  than ``δ`` are ignored and larger ones shrink by ``δ``.
* **friction model** (:class:`~admit_course.robot.baxter.JointFriction`, identified by
  :func:`identify_friction` from the observer's residual on a no-contact run): its torque
  ``F_v q̇ + F_c tanh(q̇/v_s)`` at the measured velocity is subtracted.

Order: friction model, then tare, then dead band. The corrected estimate is what the runner,
the admittance and eq. (35) see; ``signals()`` logs the raw one as ``tau_ext_hat_raw``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import lsq_linear

from admit_course.robot.baxter import JointFriction

__all__ = ["Tare", "CorrectedObserver", "identify_friction", "FrictionFit"]


@dataclass(frozen=True)
class Tare:
    """The bias of the estimate, averaged over ``[t_start, t_end)`` (s) with no contact."""

    t_start: float
    t_end: float

    def __post_init__(self):
        if not (np.isfinite(self.t_start) and np.isfinite(self.t_end) and 0 <= self.t_start < self.t_end):
            raise ValueError(f"Tare window must satisfy 0 <= t_start < t_end, got [{self.t_start}, {self.t_end})")


class CorrectedObserver:
    """An observer (``reset``, ``update``, ``tau_hat``) whose estimate is corrected.

    Parameters
    ----------
    observer
        The momentum observer (its estimate is ``τ̂_ext``, raw).
    dt : float
        Its step, s (the correction keeps its own clock: step ``k`` is ``t = k dt``, the
        runner's clock).
    tare : Tare, optional
    dead_band : float or (n,), optional
        N m, ≥ 0.
    friction : JointFriction, optional
        A friction model (one value per joint) whose torque at the measured ``q̇`` is subtracted.
    """

    def __init__(self, observer, dt: float, tare: Tare | None = None, dead_band=None,
                 friction: JointFriction | None = None):
        if not (np.isfinite(dt) and dt > 0):
            raise ValueError(f"dt must be > 0, got {dt}")
        if tare is not None and not isinstance(tare, Tare):
            raise TypeError(f"tare must be a Tare, got {type(tare).__name__}")
        if friction is not None and not isinstance(friction, JointFriction):
            raise TypeError(f"friction must be a JointFriction, got {type(friction).__name__}")
        self.observer, self.dt, self.tare, self.friction = observer, float(dt), tare, friction
        if dead_band is not None:
            db = np.asarray(dead_band, float)
            if not (np.all(np.isfinite(db)) and np.all(db >= 0)):
                raise ValueError(f"dead_band must be >= 0 (N m), got {dead_band!r}")
        self.dead_band = None if dead_band is None else np.asarray(dead_band, float)
        self._hat = None

    def reset(self, q, qd):
        self.observer.reset(q, qd)
        n = np.shape(q)[0]
        if self.friction is not None and len(self.friction.viscous) != n:
            raise ValueError(f"friction model has {len(self.friction.viscous)} joints, the observer {n}")
        if self.dead_band is not None and self.dead_band.shape not in ((), (n,)):
            raise ValueError(f"dead_band must be one number or one per joint ({n}), got shape {self.dead_band.shape}")
        self._k, self._sum, self._count = 0, np.zeros(n), 0
        self.bias = None if self.tare is not None else np.zeros(n)
        self._raw = np.zeros(n)
        self._hat = np.zeros(n)
        return self._hat

    def update(self, q, qd, tau) -> np.ndarray:
        self._k += 1
        t = self._k * self.dt
        raw = np.asarray(self.observer.update(q, qd, tau), float)
        self._raw = raw
        x = raw - self.friction.torque(qd) if self.friction is not None else raw
        if self.bias is None and t >= self.tare.t_end - 0.5 * self.dt:   # the window [t_start, t_end) closes
            if self._count == 0:
                raise ValueError(f"tare window {self.tare} holds no sample at dt = {self.dt}")
            self.bias = self._sum / self._count
        if self.bias is None:                        # the tare window is still open
            if t >= self.tare.t_start - 0.5 * self.dt:
                self._sum += x
                self._count += 1
            self._hat = np.zeros_like(x)
            return self._hat
        x = x - self.bias
        if self.dead_band is not None:
            x = np.sign(x) * np.maximum(np.abs(x) - self.dead_band, 0.0)
        self._hat = x
        return x

    def tau_hat(self) -> np.ndarray:
        """The latest corrected estimate (for eq. (35))."""
        if self._hat is None:
            raise RuntimeError("CorrectedObserver.tau_hat() called before reset()")
        return self._hat

    def signals(self) -> dict[str, np.ndarray]:
        sig = dict(self.observer.signals()) if hasattr(self.observer, "signals") else {}
        sig["tau_ext_hat_raw"] = self._raw
        return sig


@dataclass(frozen=True)
class FrictionFit:
    """Least-squares friction model of the estimate's residual on a no-contact run.

    friction : JointFriction; bias : (n,) N m, a constant term fitted alongside (the payload's
    weight, a tare); rms_residual : (n,) N m left after the fit; samples : int.
    """

    friction: JointFriction
    bias: tuple
    rms_residual: tuple
    samples: int


def identify_friction(qd, residual, v_s: float = 0.01, min_speed: float = 0.0) -> FrictionFit:
    """Fit ``residual ≈ F_v q̇ + F_c tanh(q̇/v_s) + b`` per joint (``F_v, F_c ≥ 0``).

    Parameters
    ----------
    qd : (N, n) rad/s, measured joint velocities of a run with no contact.
    residual : (N, n) N m, the observer's estimate on that run (all of it is model error).
    v_s : rad/s, the smooth sign's velocity scale; min_speed : rad/s, samples slower than this
        are left out (the sign is ill-defined at rest).

    Returns
    -------
    FrictionFit
        Bounded linear least squares (:func:`scipy.optimize.lsq_linear`) on the regressor
        ``[q̇, tanh(q̇/v_s), 1]``.
    """
    qd, residual = np.asarray(qd, float), np.asarray(residual, float)
    if qd.ndim != 2 or qd.shape != residual.shape:
        raise ValueError(f"qd and residual must be (N, n) of one shape, got {qd.shape} and {residual.shape}")
    if not (np.all(np.isfinite(qd)) and np.all(np.isfinite(residual))):
        raise ValueError("qd and residual must be finite")
    if not (np.isfinite(v_s) and v_s > 0):
        raise ValueError(f"v_s must be > 0, got {v_s}")
    fv, fc, b, rms = [], [], [], []
    count = None
    for j in range(qd.shape[1]):
        keep = np.abs(qd[:, j]) >= min_speed
        if keep.sum() < 3:
            raise ValueError(f"joint {j}: {int(keep.sum())} samples faster than min_speed = {min_speed} rad/s; need >= 3")
        v = qd[keep, j]
        X = np.column_stack([v, np.tanh(v / v_s), np.ones_like(v)])
        fit = lsq_linear(X, residual[keep, j], bounds=([0.0, 0.0, -np.inf], [np.inf, np.inf, np.inf]))
        fv.append(float(fit.x[0]))
        fc.append(float(fit.x[1]))
        b.append(float(fit.x[2]))
        rms.append(float(np.sqrt(np.mean((X @ fit.x - residual[keep, j]) ** 2))))
        count = int(keep.sum()) if count is None else min(count, int(keep.sum()))
    return FrictionFit(JointFriction(tuple(fv), tuple(fc), v_s), tuple(b), tuple(rms), count)
