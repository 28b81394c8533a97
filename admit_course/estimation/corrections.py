"""What a practitioner does to a sensorless torque estimate before it bends the trajectory.

A momentum observer built on the nominal model (eqs. 13–18) reads *everything* the model
does not explain as external torque: an unknown payload's weight (``−Jᵀ m g`` at the
gripper, plus its inertia when the arm accelerates), joint friction, a joint stop's
reaction. The admittance of eq. (19) then makes the arm yield to its own payload. Three
remedies, each applied to the observer's estimate ``τ̂_ext`` by :class:`CorrectedObserver`:

* **tare** (:class:`Tare`): the mean of ``τ̂_ext`` over a window with no contact is the bias
  ``b``; after the window the estimate is ``τ̂_ext − b``. Until ``t_end``, when the window
  closes, the corrected estimate is 0 (the admittance is engaged once the tare is known): a
  window that ends after the run leaves the estimate 0 for the whole run. While it is open
  :attr:`CorrectedObserver.tare_open` is ``True`` and ``bias`` is ``None``; the runner logs it
  per step as the signal ``tare_open`` (1 while the estimate is held at 0, then 0).
* **dead band** (``dead_band``, N m per joint): ``sign(τ̂) max(|τ̂| − δ, 0)``: estimates smaller
  than ``δ`` are ignored and larger ones shrink by ``δ``.
* **friction model** (:class:`~admit_course.robot.baxter.JointFriction`, identified by
  :func:`identify_friction` from the observer's residual on a no-contact run): its torque
  ``F_v q̇ + F_c tanh(q̇/v_s)`` at the measured velocity is subtracted.

Order: friction model, then tare, then dead band. The corrected estimate is what the runner,
the admittance and eq. (35) see; ``signals()`` logs the raw one as ``tau_ext_hat_raw``.
"""
from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np
from scipy.optimize import lsq_linear

from admit_course.checks import FLOAT64, number, numbers, same_step
from admit_course.estimation import _fast_low_pass
from admit_course.robot.baxter import JointFriction

__all__ = ["Tare", "CorrectedObserver", "LowPassEstimate", "identify_friction", "FrictionFit"]

_F64 = FLOAT64


@dataclass(frozen=True)
class Tare:
    """The bias of the estimate, averaged over ``[t_start, t_end)`` (s) with no contact."""

    t_start: float
    t_end: float

    def __post_init__(self):
        t0 = number(self.t_start, "Tare.t_start", minimum=0.0)
        t1 = number(self.t_end, "Tare.t_end", minimum=0.0)
        if not t0 < t1:
            raise ValueError(f"Tare window must satisfy 0 <= t_start < t_end, got [{t0}, {t1})")
        object.__setattr__(self, "t_start", t0)
        object.__setattr__(self, "t_end", t1)


class CorrectedObserver:
    """An observer (``reset``, ``update``, ``tau_hat``) whose estimate is corrected.

    Parameters
    ----------
    observer
        The momentum observer (its estimate is ``τ̂_ext``, raw).
    dt : float
        Its step, s (the correction keeps its own clock: step ``k`` is ``t = k dt``, the
        runner's clock). An observer with a ``dt`` of its own must have this one (the runner
        checks the wrapper's, not the observer's).
    tare : Tare, optional
        The estimate is 0 until ``tare.t_end`` (the window closes); :attr:`tare_open` says so.
    dead_band : float or (n,), optional
        N m, ≥ 0.
    friction : JointFriction, optional
        A friction model (one value per joint) whose torque at the measured ``q̇`` is subtracted.
    """

    def __init__(self, observer, dt: float, tare: Tare | None = None, dead_band=None,
                 friction: JointFriction | None = None):
        for method in ("reset", "update"):
            if not callable(getattr(observer, method, None)):
                raise TypeError(f"observer must be an observer (reset, update), got {type(observer).__name__} "
                                f"without {method}()")
        dt = number(dt, "CorrectedObserver dt", minimum=0.0, exclusive=True)
        same_step(observer, dt, "observer", "CorrectedObserver", "build both with the plant's dt")
        if tare is not None and not isinstance(tare, Tare):
            raise TypeError(f"tare must be a Tare, got {type(tare).__name__}")
        if friction is not None and not isinstance(friction, JointFriction):
            raise TypeError(f"friction must be a JointFriction, got {type(friction).__name__}")
        self.observer, self.dt, self.tare, self.friction = observer, float(dt), tare, friction
        if dead_band is not None:
            db = numbers(dead_band, "dead_band", error=ValueError)
            if not (np.all(np.isfinite(db)) and np.all(db >= 0)):
                raise ValueError(f"dead_band must be >= 0 (N m), got {dead_band!r}")
            if db.ndim > 1:
                raise ValueError(f"dead_band must be one number or one per joint, got shape {db.shape}")
            dead_band = db
        self.dead_band = dead_band
        self._hat = None
        self._signals = getattr(observer, "signals", None)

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
        raw = self.observer.update(q, qd, tau)
        if type(raw) is not np.ndarray or raw.dtype != _F64:
            raw = np.asarray(raw, float)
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
            self._hat = np.zeros(x.shape)
            return self._hat
        x = x - self.bias
        if self.dead_band is not None:
            x = np.sign(x) * np.maximum(np.abs(x) - self.dead_band, 0.0)
        self._hat = x
        return x

    @property
    def tare_open(self) -> bool:
        """``True`` while the tare window has not closed (before ``tare.t_end``): the bias is
        not known yet and the corrected estimate is held at 0. ``False`` without a tare."""
        return self.tare is not None and getattr(self, "bias", None) is None

    def tau_hat(self) -> np.ndarray:
        """The latest corrected estimate (for eq. (35))."""
        if self._hat is None:
            raise RuntimeError("CorrectedObserver.tau_hat() called before reset()")
        return self._hat

    def signals(self) -> dict[str, np.ndarray]:
        sig = dict(self._signals()) if self._signals is not None else {}
        sig["tau_ext_hat_raw"] = self._raw
        if self.tare is not None:   # 1 while the estimate is held at 0 for the tare, then 0
            sig["tare_open"] = 1.0 if self.bias is None else 0.0     # (tare_open)
        return sig


@dataclass(frozen=True)
class FrictionFit:
    """Least-squares friction model of the estimate's residual on a no-contact run.

    friction : JointFriction; bias : (n,) N m, a constant term fitted alongside (the payload's
    weight, a tare); rms_residual : (n,) N m left after the fit; samples : int;
    coulomb_fitted : (n,) bool, ``False`` for a joint that moved in one direction only, whose
    Coulomb term could not be told from the bias (its ``F_c`` is 0, see :func:`identify_friction`).
    """

    friction: JointFriction
    bias: tuple
    rms_residual: tuple
    samples: int
    coulomb_fitted: tuple = ()


#: a regressor whose columns (scaled to unit length) have singular values below this fraction of
#: the largest is rank-deficient: its terms cannot be told apart
_RANK_TOL = 1e-9
#: a joint that moved one way only, over which the smooth sign ``tanh(q̇/v_s)`` spans less than
#: this, gives its Coulomb term as a constant (0.1 % of ``F_c``): the bias's, whatever the rank
#: test says of a column that differs from the constant in its sixth digit
_ONE_WAY_SPREAD = 1e-3


def _full_rank(X: np.ndarray) -> bool:
    norms = np.linalg.norm(X, axis=0)
    if np.any(norms == 0.0):
        return False
    sv = np.linalg.svd(X / norms, compute_uv=False)
    return bool(sv[-1] >= _RANK_TOL * sv[0])


def _check_regressor(X: np.ndarray, v: np.ndarray, v_s: float, j: int) -> bool:
    """Whether joint ``j``'s regressor ``X = [q̇, tanh(q̇/v_s), 1]`` (``v``: its ``q̇``) is full
    rank (``True``), or rank-deficient only because the joint moved in one direction, faster than
    ``v_s`` (``False``: its smooth sign spans less than :data:`_ONE_WAY_SPREAD`, the Coulomb term is
    then a constant, like the bias, and ``[q̇, 1]`` is fitted).
    Any other rank deficiency (no motion, a constant velocity, too few distinct velocities) is a
    ``ValueError`` naming the joint and why."""
    if not np.any(v):
        raise ValueError(f"joint {j}: no motion (qd = 0 in every sample): friction cannot be identified "
                         f"from a run where the joint does not move; use a run that moves it both ways")
    one_way = bool(np.all(v > 0) or np.all(v < 0))
    if one_way and np.ptp(X[:, 1]) < _ONE_WAY_SPREAD and _full_rank(X[:, [0, 2]]):
        return False
    if _full_rank(X):
        return True
    if np.ptp(v) <= 1e-12 * np.max(np.abs(v)):
        why = (f"constant velocity (qd = {v[0]:g} rad/s in every sample): the viscous, Coulomb and "
               f"constant terms cannot be told apart")
    elif one_way and _full_rank(X[:, [0, 2]]):
        return False
    else:
        why = "too few distinct velocities to tell the viscous, Coulomb and constant terms apart"
    raise ValueError(f"joint {j}: the regressor [qd, tanh(qd/v_s), 1] is rank-deficient: {why}; "
                     f"use a run that moves the joint both ways at varying speed")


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
        ``[q̇, tanh(q̇/v_s), 1]``. A joint that moved in one direction only, faster than ``v_s``,
        has ``tanh(q̇/v_s)`` constant, so its Coulomb term cannot be told from the bias: it is
        fitted on ``[q̇, 1]`` with ``F_c = 0`` (the constant goes to ``bias``), its
        ``coulomb_fitted`` is ``False`` and a ``RuntimeWarning`` names it.

    Raises
    ------
    ValueError
        If the regressor of a joint is otherwise rank-deficient, so that its terms cannot be told
        apart (the message names the joint and why): no motion (``q̇ = 0``), a constant
        velocity, too few distinct velocities.
    """
    v_s = number(v_s, "v_s", minimum=0.0, exclusive=True)
    min_speed = number(min_speed, "min_speed", minimum=0.0)
    qd, residual = numbers(qd, "qd", error=ValueError), numbers(residual, "residual", error=ValueError)
    if qd.ndim != 2 or qd.shape != residual.shape:
        raise ValueError(f"qd and residual must be (N, n) of one shape, got {qd.shape} and {residual.shape}")
    if not (np.all(np.isfinite(qd)) and np.all(np.isfinite(residual))):
        raise ValueError("qd and residual must be finite")
    fv, fc, b, rms, fitted = [], [], [], [], []
    count = None
    for j in range(qd.shape[1]):
        keep = np.abs(qd[:, j]) >= min_speed
        if keep.sum() < 3:
            raise ValueError(f"joint {j}: {int(keep.sum())} samples faster than min_speed = {min_speed} rad/s; need >= 3")
        v = qd[keep, j]
        X = np.column_stack([v, np.tanh(v / v_s), np.ones_like(v)])
        with_coulomb = _check_regressor(X, v, v_s, j)
        if with_coulomb:
            fit = lsq_linear(X, residual[keep, j], bounds=([0.0, 0.0, -np.inf], [np.inf, np.inf, np.inf]))
            x = fit.x
        else:
            warnings.warn(f"identify_friction: joint {j} moved in one direction only (qd from {v.min():g} to "
                          f"{v.max():g} rad/s, v_s = {v_s:g}): its Coulomb term cannot be told from the bias, "
                          f"so F_c = 0 is fitted (coulomb_fitted[{j}] = False); use a run that moves it both ways",
                          RuntimeWarning, stacklevel=2)
            fit = lsq_linear(X[:, [0, 2]], residual[keep, j], bounds=([0.0, -np.inf], [np.inf, np.inf]))
            x = np.array([fit.x[0], 0.0, fit.x[1]])
        fitted.append(with_coulomb)
        fv.append(float(x[0]))
        fc.append(float(x[1]))
        b.append(float(x[2]))
        rms.append(float(np.sqrt(np.mean((X @ x - residual[keep, j]) ** 2))))
        count = int(keep.sum()) if count is None else min(count, int(keep.sum()))
    return FrictionFit(JointFriction(tuple(fv), tuple(fc), v_s), tuple(b), tuple(rms), count, tuple(fitted))


class LowPassEstimate:
    """``τ̂`` for eq. (35) through a first-order low-pass of cut-off ``ω_c`` (rad/s):
    ``y ← y + (1 − e^{−ω_c dt}) (τ̂ − y)`` once per controller call; ``ω_c = inf`` passes it.

    ``backend="numba"`` (default) takes the step in one compiled call when ``source()`` gives a
    float64 ndarray (:mod:`._fast_low_pass`, equal bit for bit); ``"numpy"``: the line as written."""

    def __init__(self, source, cutoff: float, dt: float, n: int, backend: str = "numba"):
        if not (cutoff > 0) or math.isnan(cutoff):
            raise ValueError(f"LowPassEstimate cutoff must be > 0 (inf: unfiltered), got {cutoff}")
        if backend not in ("numba", "numpy"):
            raise ValueError(f"backend must be 'numba' or 'numpy', got {backend!r}")
        self.source, self.alpha = source, 1.0 - math.exp(-cutoff * dt) if math.isfinite(cutoff) else 1.0
        self.backend, self._compiled = backend, backend == "numba"
        self.y = np.zeros(n)

    def __call__(self) -> np.ndarray:
        x, y = self.source(), self.y
        if self._compiled and type(x) is np.ndarray and x.dtype == _F64 and x.ndim == 1 and type(y) is np.ndarray:
            out = _fast_low_pass._low_pass_step(y, self.alpha, x)
            if out is not None:
                self.y = out
                return out
        self.y = y + self.alpha * (x - y)
        return self.y
