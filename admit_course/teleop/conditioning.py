"""Trajectory conditioning: ~30 Hz noisy, gappy arm angles -> smooth ``q_d, q̇_d, q̈_d`` at the
control rate.

The paper feeds Kinect angles to the controller as the desired trajectory (§II-A, §IV-B); a
controller needs ``q_d`` continuous with bounded ``q̇_d, q̈_d``. Three steps, per angle:

1. **Gaps** (angles invalid in a frame: a joint not tracked, degenerate geometry, or *inferred*
   if ``inferred="missing"``), filled by ``missing``:

   - ``"interpolate"`` (default): linear in time between the neighbouring valid samples; held
     before the first and after the last valid sample;
   - ``"hold"``: the last valid value (the first valid one before it);
   - ``"drop"``: frames with any invalid angle are removed (the filter sees a longer step).

   An angle with no valid sample at all raises :class:`ConditioningError` naming it.
2. **Filtering and differentiation**: a constant-acceleration Kalman filter per angle
   (``filterpy.kalman.KalmanFilter``, state ``x = [q, q̇, q̈]``, measurement ``z = q``),
   on the frames' own (irregular) time steps::

       F(dt) = [[1, dt, dt²/2], [0, 1, dt], [0, 0, 1]]      (constant acceleration)
       Q(dt) = q_c * [[dt⁵/20, dt⁴/8, dt³/6], [dt⁴/8, dt³/3, dt²/2], [dt³/6, dt²/2, dt]]
                                                              (white jerk, spectral density q_c)
       R = meas_std²

   followed (``smoother=True``, default, for recordings) by the Rauch–Tung–Striebel smoother
   (no lag); ``smoother=False`` keeps the causal filter (what a live teleoperation would use:
   its state jumps at each frame, so step 3 needs large, bounded accelerations between frames,
   and joining frame ``k`` to ``k+1`` looks one frame ahead, i.e. a one-frame delay live).
   Angles are unwrapped first (a yaw crossing ±pi is continuous).
3. **Resampling** to ``rate`` Hz: on each frame interval a quintic Hermite polynomial matches
   the filtered ``(q, q̇, q̈)`` at both ends, so ``q_d, q̇_d, q̈_d`` are continuous (C²) and
   ``q̇_d, q̈_d`` are the exact derivatives of ``q_d``.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from filterpy.common import Q_continuous_white_noise
from filterpy.kalman import KalmanFilter

__all__ = ["ConditioningError", "KalmanTuning", "Conditioned", "fill_gaps", "kalman_ca",
           "quintic_resample", "condition", "MISSING_POLICIES"]

MISSING_POLICIES = ("interpolate", "hold", "drop")


class ConditioningError(ValueError):
    """The angle series cannot be conditioned (no valid sample, too few frames, bad shapes)."""


@dataclass(frozen=True)
class KalmanTuning:
    """Constant-acceleration Kalman filter tuning (one value or one per angle).

    meas_std : rad, measurement noise of an angle (Kinect jitter seen through the geometry)
    q_c : rad²/s⁵, spectral density of the white jerk (how fast the operator may change
        acceleration); tuned in ``notebooks/01_geometry_vector.ipynb``
    """

    meas_std: float | tuple = 0.03
    q_c: float | tuple = 50.0

    def arrays(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        """``(meas_std, q_c)`` as ``(n,)`` arrays, checked."""
        r, qc = (self._per_angle(name, n) for name in ("meas_std", "q_c"))
        if np.any(~np.isfinite(r)) or np.any(r <= 0):
            raise ConditioningError(f"KalmanTuning.meas_std must be > 0, got {self.meas_std}")
        if np.any(~np.isfinite(qc)) or np.any(qc <= 0):
            raise ConditioningError(f"KalmanTuning.q_c must be > 0, got {self.q_c}")
        return r, qc

    def _per_angle(self, name: str, n: int) -> np.ndarray:
        v = np.asarray(getattr(self, name), float)
        if v.ndim > 1 or v.size not in (1, n):
            raise ConditioningError(f"KalmanTuning.{name} must be one value or {n} (one per angle), got {v.size}")
        return np.broadcast_to(v.reshape(-1), (n,)).copy()


def _check_series(t, q, valid, names):
    t = np.asarray(t, float)
    q = np.asarray(q, float)
    if q.ndim != 2 or t.ndim != 1 or q.shape[0] != t.size:
        raise ConditioningError(f"expected t (T,) and q (T, n), got {t.shape} and {q.shape}")
    if valid is not None and np.shape(valid) != q.shape:
        raise ConditioningError(f"valid must have the shape of q {q.shape}, got {np.shape(valid)}")
    valid = np.isfinite(q) if valid is None else (np.asarray(valid, bool) & np.isfinite(q))
    if t.size < 2:
        raise ConditioningError(f"need at least 2 frames, got {t.size}")
    if not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
        raise ConditioningError("frame times must be finite and strictly increasing")
    names = list(names) if names is not None else [f"angle {i}" for i in range(q.shape[1])]
    for i, name in enumerate(names):
        if not valid[:, i].any():
            raise ConditioningError(f"{name}: no valid sample in the whole recording (arm never tracked?)")
    return t, q, valid, names


def fill_gaps(t, q, valid=None, missing: str = "interpolate", names=None) -> tuple[np.ndarray, np.ndarray, dict]:
    """Step 1: fill (or drop) invalid samples. Returns ``(t, q, info)`` with no NaN left.

    ``info``: ``{"filled": {name: count}, "dropped_frames": count, "policy": missing}``.
    """
    if missing not in MISSING_POLICIES:
        raise ConditioningError(f"missing must be one of {MISSING_POLICIES}, got {missing!r}")
    t, q, valid, names = _check_series(t, q, valid, names)
    info = {"policy": missing, "filled": {n: int((~valid[:, i]).sum()) for i, n in enumerate(names)},
            "dropped_frames": 0}
    if missing == "drop":
        keep = valid.all(axis=1)
        if keep.sum() < 2:
            raise ConditioningError(f"missing='drop' leaves {int(keep.sum())} frame(s); use 'interpolate' or 'hold'")
        info["dropped_frames"] = int((~keep).sum())
        info["filled"] = {n: 0 for n in names}
        return t[keep], q[keep].copy(), info
    out = q.copy()
    for i in range(q.shape[1]):
        v = valid[:, i]
        if v.all():
            continue
        tv, qv = t[v], np.unwrap(q[v, i])
        if missing == "interpolate":
            out[:, i] = np.interp(t, tv, qv)
        else:  # hold: index of the last valid sample at or before each frame
            idx = np.maximum.accumulate(np.where(v, np.arange(t.size), -1))
            first = int(np.argmax(v))
            idx[idx < 0] = first
            full = np.empty(t.size)
            full[v] = qv
            out[:, i] = full[idx]
    return t, out, info


def kalman_ca(t, z, meas_std: float, q_c: float, smoother: bool = True) -> np.ndarray:
    """Step 2 for one angle: constant-acceleration Kalman filter (and RTS smoother).

    Parameters
    ----------
    t : (T,) s; z : (T,) rad measurements (no NaN)
    meas_std : rad; q_c : rad²/s⁵ (see :class:`KalmanTuning`)

    Returns
    -------
    x : (T, 3) estimates ``[q, q̇, q̈]`` (rad, rad/s, rad/s²) at the frame times.

    Raises
    ------
    ConditioningError
        If ``z`` is not finite (fill the gaps first, :func:`fill_gaps`), the shapes differ or
        the times do not increase.
    """
    t, z = np.asarray(t, float), np.asarray(z, float)
    if t.ndim != 1 or z.shape != t.shape or t.size < 1:
        raise ConditioningError(f"kalman_ca: expected t and z of the same shape (T,), got {t.shape} and {z.shape}")
    if not np.all(np.isfinite(z)):
        raise ConditioningError(f"kalman_ca: measurement {int(np.argmax(~np.isfinite(z)))} is not finite (fill the gaps first)")
    if not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
        raise ConditioningError("kalman_ca: frame times must be finite and strictly increasing")
    kf = KalmanFilter(dim_x=3, dim_z=1)
    kf.H = np.array([[1.0, 0.0, 0.0]])
    kf.R = np.array([[meas_std**2]])
    kf.x = np.array([z[0], 0.0, 0.0])
    # the operator starts (nearly) at rest: small initial rate uncertainty, so the causal filter
    # has no start-up spike in q̈
    kf.P = np.diag([meas_std**2, 0.05, 0.5])
    T = t.size
    Xs, Ps, Fs, Qs = np.zeros((T, 3)), np.zeros((T, 3, 3)), np.zeros((T, 3, 3)), np.zeros((T, 3, 3))
    kf.update(np.array([z[0]]))
    Xs[0], Ps[0], Fs[0], Qs[0] = kf.x, kf.P, np.eye(3), np.zeros((3, 3))
    for k in range(1, T):
        dt = t[k] - t[k - 1]
        F = np.array([[1.0, dt, 0.5 * dt**2], [0.0, 1.0, dt], [0.0, 0.0, 1.0]])  # constant acceleration
        Q = Q_continuous_white_noise(dim=3, dt=dt, spectral_density=q_c)  # white jerk
        kf.predict(F=F, Q=Q)
        kf.update(np.array([z[k]]))
        Xs[k], Ps[k], Fs[k], Qs[k] = kf.x, kf.P, F, Q
    if smoother and T > 1:
        # filterpy's RTS uses Fs[k+1], Qs[k+1] for the step k -> k+1
        Xs, _, _, _ = kf.rts_smoother(Xs[..., None], Ps, Fs, Qs)
        Xs = Xs[..., 0]
    return Xs


def quintic_resample(t, x, t_out) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Step 3: C² quintic Hermite interpolation of ``x = [q, q̇, q̈]`` given at knots ``t``.

    Parameters
    ----------
    t : (T,) s knots; x : (T, 3, n) or (T, 3) states at the knots; t_out : (N,) s (clipped to
        ``[t[0], t[-1]]``)

    Returns
    -------
    q, qd, qdd : (N, n) (or (N,)) at ``t_out``; on each interval the polynomial
        ``p(s) = sum c_i s^i``, ``s = (t - t_k) / h``, matches ``q, q̇, q̈`` at both knots.
    """
    t = np.asarray(t, float)
    x = np.asarray(x, float)
    if t.ndim != 1 or t.size < 2 or x.shape[:2] != (t.size, 3) or x.ndim not in (2, 3):
        raise ConditioningError(f"quintic_resample: expected t (T >= 2,) and x (T, 3[, n]), got {t.shape} and {x.shape}")
    if np.any(np.diff(t) <= 0):
        raise ConditioningError("quintic_resample: knots must be strictly increasing")
    squeeze = x.ndim == 2
    if squeeze:
        x = x[..., None]
    t_out = np.clip(np.asarray(t_out, float), t[0], t[-1])
    k = np.clip(np.searchsorted(t, t_out, side="right") - 1, 0, t.size - 2)
    h = (t[k + 1] - t[k])[:, None]
    s = ((t_out - t[k])[:, None]) / h
    p0, v0, a0 = x[k, 0], x[k, 1] * h, x[k, 2] * h**2
    p1, v1, a1 = x[k + 1, 0], x[k + 1, 1] * h, x[k + 1, 2] * h**2
    c0, c1, c2 = p0, v0, 0.5 * a0
    dp = p1 - p0
    c3 = 10 * dp - 6 * v0 - 4 * v1 - 1.5 * a0 + 0.5 * a1
    c4 = -15 * dp + 8 * v0 + 7 * v1 + 1.5 * a0 - a1
    c5 = 6 * dp - 3 * v0 - 3 * v1 - 0.5 * a0 + 0.5 * a1
    q = c0 + s * (c1 + s * (c2 + s * (c3 + s * (c4 + s * c5))))
    qd = (c1 + s * (2 * c2 + s * (3 * c3 + s * (4 * c4 + s * 5 * c5)))) / h
    qdd = (2 * c2 + s * (6 * c3 + s * (12 * c4 + s * 20 * c5))) / h**2
    if squeeze:
        return q[:, 0], qd[:, 0], qdd[:, 0]
    return q, qd, qdd


@dataclass(frozen=True)
class Conditioned:
    """A conditioned trajectory at the control rate.

    t : (N,) s, ``t[0]`` = first frame time; q, qd, qdd : (N, n) rad, rad/s, rad/s²;
    knots : (T, 3, n) the filtered ``[q, q̇, q̈]`` at the frame times ``t_frames``;
    info : gaps filled, tuning, bounds (JSON-serialisable)
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    t_frames: np.ndarray
    knots: np.ndarray
    info: dict = field(default_factory=dict)


def condition(t, q, valid=None, *, rate: float = 1000.0, missing: str = "interpolate",
              tuning: KalmanTuning | None = None, smoother: bool = True, names=None) -> Conditioned:
    """Steps 1–3: gaps, Kalman filtering/differentiation, C² resampling to ``rate`` Hz.

    Parameters
    ----------
    t : (T,) s frame times; q : (T, n) rad angles (NaN where invalid); valid : (T, n) bool
    rate : Hz, output rate (the controller's, e.g. 1000)
    missing : "interpolate" | "hold" | "drop" (see the module docstring)
    tuning : :class:`KalmanTuning`; smoother : RTS smoothing (offline) or causal filter
    names : angle names for messages and ``info``
    """
    if not (np.isfinite(rate) and rate > 0):
        raise ConditioningError(f"rate must be a positive number of Hz, got {rate}")
    tuning = tuning or KalmanTuning()
    tf, qf, info = fill_gaps(t, q, valid, missing, names)
    names = list(info["filled"])
    n = qf.shape[1]
    r, qc = tuning.arrays(n)
    qf = np.unwrap(qf, axis=0)
    knots = np.stack([kalman_ca(tf, qf[:, i], r[i], qc[i], smoother) for i in range(n)], axis=-1)
    N = int(np.floor((tf[-1] - tf[0]) * rate + 1e-9)) + 1
    t_out = tf[0] + np.arange(N) / rate
    qo, qdo, qddo = quintic_resample(tf, knots, t_out)
    info.update({
        "rate": float(rate), "frames": int(tf.size), "smoother": bool(smoother),
        "meas_std": r.tolist(), "q_c": qc.tolist(), "names": names,
        "max_abs_qd": dict(zip(names, np.max(np.abs(qdo), axis=0).tolist())),
        "max_abs_qdd": dict(zip(names, np.max(np.abs(qddo), axis=0).tolist())),
        "max_step": dict(zip(names, (np.max(np.abs(np.diff(qo, axis=0)), axis=0) if N > 1 else np.zeros(n)).tolist())),
    })
    return Conditioned(t_out, qo, qdo, qddo, tf, knots, info)
