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
   ``q̇_d, q̈_d`` are the exact derivatives of ``q_d``. The output grid is uniform, the
   controller's: ``t_k = t_0 + k / rate`` from the first frame ``t_0``, up to the last grid point
   at or before the last frame ``t_1`` (within 1e-9 of a grid step). The grid is never stretched
   to end exactly on ``t_1``: the last ``t_1 - t_N`` (less than one step ``1 / rate``; reported
   as ``info["tail_s"]``) is not sampled. At 1 kHz that is under 1 ms; at 1 Hz a 19.963 s
   recording ends at 19.0 s. A rate that gives fewer than two samples over the recording is
   refused (:class:`ConditioningError` naming the rate, the duration and the lowest rate).

**Long gaps are never bridged.** Across an interval without data the filter's prediction and the
quintic are extrapolations: over seconds they swing arbitrarily far (tens to millions of rad).
So a *gap* — two consecutive frames more than ``max_gap`` apart (default :data:`MAX_GAP` = 0.2 s,
six frame periods at 30 Hz: five frames lost in a row), or an angle with no valid sample for
longer than that (with ``missing="drop"``: no frame with every angle valid) — is handled by
``gaps``:

- ``"refuse"`` (default): :class:`GapError` names the frame after the gap, its time and the
  gap's length;
- ``"hold"``: the recording is split into segments at each gap, each segment conditioned on its
  own; inside a gap the target holds the last filtered value of the segment before with
  ``q̇_d = q̈_d = 0``, and where the next segment starts it resumes at that segment's first value.
  The target is then only piecewise C² (a velocity step where a hold starts, a position step
  where it ends); ``info["gaps"]`` lists every hold (frames, times, the resume step per angle)
  and ``info["continuous"]`` is ``False``. The gaps up to ``max_gap`` are bridged by step 1 as before.

**Untracked ends are gaps too.** An angle with no valid sample over the first (or last) more than
``max_gap`` seconds of the recording would be held at its first (last) valid value there, and the
smoother would invent motion into it. Such an end is handled by ``ends``:

- ``"refuse"`` (default): :class:`GapError` names the angles, the span (frames and times) and the
  option;
- ``"trim"``: the series is cut to the frames where every angle has had a valid sample
  (from the latest first valid frame to the earliest last valid one); ``info["trimmed"]`` gives
  the kept range (frames and times) and how many seconds were cut at each end, and the output
  grid starts at the first kept frame. ``info["trimmed"]`` is ``None`` when nothing was cut.

Untracked ends up to ``max_gap`` are bridged by step 1 (held at the nearest valid value). With
``missing="drop"`` the frames of an untracked end are dropped like any other (counted in
``info["dropped_frames"]``; the output grid starts at the first kept frame), so ``ends`` has nothing to do.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from filterpy.common import Q_continuous_white_noise
from filterpy.kalman import KalmanFilter

from admit_course import checks

__all__ = ["ConditioningError", "GapError", "KalmanTuning", "Conditioned", "fill_gaps", "kalman_ca",
           "quintic_resample", "condition", "find_gaps", "MISSING_POLICIES", "GAP_POLICIES", "MAX_GAP",
           "MIN_MEAS_STD", "grid_size", "END_POLICIES", "find_ends"]

MISSING_POLICIES = ("interpolate", "hold", "drop")
GAP_POLICIES = ("refuse", "hold")
END_POLICIES = ("refuse", "trim")
#: longest interval without data (s) that the conditioning bridges: six frame periods at 30 Hz
#: (five frames lost in a row; the shipped recordings lose at most two). Longer gaps: ``gaps``.
MAX_GAP = 0.2
#: smallest measurement noise (rad) the filter takes: a nanoradian, far below any sensor's
#: resolution (a Kinect angle's noise is about 0.03 rad). Far smaller values (1e-160 and below)
#: make ``R = meas_std²`` underflow to 0 and the innovation covariance singular.
MIN_MEAS_STD = 1e-9


class ConditioningError(ValueError):
    """The angle series cannot be conditioned (no valid sample, too few frames, bad shapes)."""


class GapError(ConditioningError):
    """A gap longer than ``max_gap`` with ``gaps="refuse"`` (the message names frame, time, length)."""


@dataclass(frozen=True)
class KalmanTuning:
    """Constant-acceleration Kalman filter tuning (one value or one per angle).

    meas_std : rad, measurement noise of an angle (Kinect jitter seen through the geometry),
        at least :data:`MIN_MEAS_STD`
    q_c : rad²/s⁵, spectral density of the white jerk (how fast the operator may change
        acceleration), > 0; tuned in ``notebooks/01_geometry_vector.ipynb``
    """

    meas_std: float | tuple = 0.03
    q_c: float | tuple = 50.0

    def __post_init__(self):
        self._values(None)   # refused when made, not first when used

    def arrays(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        """``(meas_std, q_c)`` as ``(n,)`` arrays, checked."""
        return self._values(n)

    def _values(self, n: int | None) -> tuple[np.ndarray, np.ndarray]:
        r, qc = (self._per_angle(name, n) for name in ("meas_std", "q_c"))
        if np.any(~np.isfinite(r)) or np.any(r < MIN_MEAS_STD):
            raise ConditioningError(f"KalmanTuning.meas_std must be finite and >= {MIN_MEAS_STD:g} rad "
                                    f"(MIN_MEAS_STD), got {self.meas_std}")
        if np.any(~np.isfinite(qc)) or np.any(qc <= 0):
            raise ConditioningError(f"KalmanTuning.q_c must be finite and > 0, got {self.q_c}")
        return r, qc

    def _per_angle(self, name: str, n: int) -> np.ndarray:
        raw = getattr(self, name)
        v = checks.numbers(raw, f"KalmanTuning.{name}", "a number or one number per angle", error=ConditioningError)
        if v.ndim > 1:
            raise ConditioningError(f"KalmanTuning.{name} must be one value or a flat sequence (one per angle), "
                                    f"got shape {v.shape}")
        if v.size == 0 or (n is not None and v.size not in (1, n)):
            raise ConditioningError(f"KalmanTuning.{name} must be one value or {n or 'one per angle'}"
                                    f"{' (one per angle)' if n else ''}, got {v.size}")
        return np.broadcast_to(v.reshape(-1), (n or v.size,)).copy()


def _check_series(t, q, valid, names):
    t = np.asarray(t, float)
    q = np.asarray(q, float)
    if q.ndim != 2 or t.ndim != 1 or q.shape[0] != t.size:
        raise ConditioningError(f"expected t (T,) and q (T, n), got {t.shape} and {q.shape}")
    if valid is not None and np.shape(valid) != q.shape:
        raise ConditioningError(f"valid must have the shape of q {q.shape}, got {np.shape(valid)}")
    valid = np.isfinite(q) if valid is None else (np.asarray(valid, bool) & np.isfinite(q))
    if t.size < 2:
        raise ConditioningError(f"need at least 2 frames to condition, got {t.size}")
    if not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
        raise ConditioningError("frame times must be finite and strictly increasing")
    names = list(names) if names is not None else [f"angle {i}" for i in range(q.shape[1])]
    if len(names) != q.shape[1]:
        raise ConditioningError(f"names must give one name per angle ({q.shape[1]}), got {len(names)}")
    for i, name in enumerate(names):
        if not valid[:, i].any():
            raise ConditioningError(f"{name}: no valid sample in the whole recording (every value NaN or marked "
                                    f"invalid)")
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
        If ``z`` is not finite (fill the gaps first, :func:`fill_gaps`), the shapes differ, the
        times do not increase, ``meas_std`` is not a number >= :data:`MIN_MEAS_STD` or ``q_c``
        not a number > 0.
    """
    meas_std = checks.number(meas_std, "kalman_ca: meas_std", minimum=MIN_MEAS_STD, error=ConditioningError)
    q_c = checks.number(q_c, "kalman_ca: q_c", minimum=0.0, exclusive=True, error=ConditioningError)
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
    if not np.all(np.isfinite(Xs)):
        k = int(np.argmax(~np.all(np.isfinite(Xs), axis=1)))
        raise ConditioningError(f"kalman_ca: the filter's estimate is not finite at frame {k} (t = {t[k]:.3f} s) with "
                                f"meas_std = {meas_std:g} rad, q_c = {q_c:g} rad²/s⁵: choose a tuning nearer the "
                                f"angles' scale")
    return Xs


def quintic_resample(t, x, t_out) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Step 3: C² quintic Hermite interpolation of ``x = [q, q̇, q̈]`` given at knots ``t``.

    Parameters
    ----------
    t : (T,) s knots; x : (T, 3, n) or (T, 3) states at the knots; t_out : (N,) s, finite
        (clipped to ``[t[0], t[-1]]``: the end values are held)

    Returns
    -------
    q, qd, qdd : (N, n) (or (N,)) at ``t_out``; on each interval the polynomial
        ``p(s) = sum c_i s^i``, ``s = (t - t_k) / h``, matches ``q, q̇, q̈`` at both knots.
    """
    t = np.asarray(t, float)
    x = np.asarray(x, float)
    if t.ndim != 1 or t.size < 2 or x.shape[:2] != (t.size, 3) or x.ndim not in (2, 3):
        raise ConditioningError(f"quintic_resample: expected t (T >= 2,) and x (T, 3[, n]), got {t.shape} and {x.shape}")
    if not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
        raise ConditioningError("quintic_resample: knots must be finite and strictly increasing")
    if not np.all(np.isfinite(x)):
        raise ConditioningError("quintic_resample: the states x at the knots contain non-finite values")
    t_out = np.asarray(t_out, float)
    if t_out.ndim != 1:
        raise ConditioningError(f"quintic_resample: t_out must be a 1-D array of times, got shape {t_out.shape}")
    if not np.all(np.isfinite(t_out)):
        raise ConditioningError(f"quintic_resample: t_out contains non-finite times (index "
                                f"{int(np.argmax(~np.isfinite(t_out)))}: {t_out[~np.isfinite(t_out)][0]})")
    squeeze = x.ndim == 2
    if squeeze:
        x = x[..., None]
    t_out = np.clip(t_out, t[0], t[-1])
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

    t : (N >= 2,) s, uniform at the rate, ``t[0]`` = first frame time, ``t[-1]`` the last grid point
    at or before the last frame (module docstring, step 3); q, qd, qdd : (N, n) rad, rad/s, rad/s²;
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


def find_gaps(t, valid, max_gap: float = MAX_GAP, names=None) -> list[dict]:
    """The gaps of a series: the intervals longer than ``max_gap`` (s) between two valid samples
    of an angle (a timestamp gap is one for every angle), merged across angles.

    Parameters
    ----------
    t : (T,) s, strictly increasing; valid : (T, n) bool; names : angle names for the result

    Returns
    -------
    One dict per gap, in time order: ``before`` / ``after`` the frames that bound it (the last
    frame with data before, the first after), ``t_start`` / ``t_end`` their times (s),
    ``duration_s``, ``angles`` (the angles without a valid sample over it) and ``no_frames``
    (``True``: no frame at all in it, a gap of the timestamps).
    """
    t = np.asarray(t, float)
    valid = np.asarray(valid, bool)
    if t.ndim != 1 or valid.ndim != 2 or valid.shape[0] != t.size:
        raise ConditioningError(f"find_gaps: expected t (T,) and valid (T, n) (one column per angle), got "
                                f"{t.shape} and {valid.shape}")
    if not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
        raise ConditioningError("find_gaps: frame times must be finite and strictly increasing")
    max_gap = checks.number(max_gap, "max_gap", minimum=0.0, exclusive=True, error=ConditioningError)
    names = list(names) if names is not None else [f"angle {i}" for i in range(valid.shape[1])]
    if len(names) != valid.shape[1]:
        raise ConditioningError(f"find_gaps: names must give one name per column of valid ({valid.shape[1]}), "
                                f"got {len(names)}")
    spans = []
    for i in range(valid.shape[1]):
        k = np.flatnonzero(valid[:, i])
        if k.size < 2:
            continue
        for j in np.flatnonzero(np.diff(t[k]) > max_gap):
            spans.append([int(k[j]), int(k[j + 1]), {names[i]}])
    spans.sort(key=lambda s: (s[0], s[1]))
    merged: list = []
    for a, b, who in spans:
        if merged and a < merged[-1][1]:
            merged[-1][1] = max(merged[-1][1], b)
            merged[-1][2] |= who
        else:
            merged.append([a, b, set(who)])
    return [{"before": a, "after": b, "t_start": float(t[a]), "t_end": float(t[b]),
             "duration_s": float(t[b] - t[a]), "angles": [n for n in names if n in who], "no_frames": b == a + 1}
            for a, b, who in merged]


def find_ends(t, valid, max_gap: float = MAX_GAP, names=None) -> dict:
    """The untracked ends of a series: ``{"start": ..., "end": ...}``, each ``None`` or a dict
    ``{"angles", "frames": [first, last], "t_start", "t_end", "duration_s"}`` of the span before
    the first (after the last) valid sample of the angles for which it exceeds ``max_gap`` s;
    ``"keep"``: the frames ``[a, b]`` where every angle has had a valid sample."""
    t = np.asarray(t, float)
    valid = np.asarray(valid, bool)
    names = list(names) if names is not None else [f"angle {i}" for i in range(valid.shape[1])]
    any_valid = valid.any(axis=0)
    first = np.where(any_valid, np.argmax(valid, axis=0), 0)
    last = np.where(any_valid, t.size - 1 - np.argmax(valid[::-1], axis=0), t.size - 1)
    out: dict = {"start": None, "end": None, "keep": [int(first.max()), int(last.min())]}
    lead = t[first] - t[0]
    trail = t[-1] - t[last]
    if np.any(lead > max_gap):
        k = int(first.max())
        out["start"] = {"angles": [n for n, x in zip(names, lead) if x > max_gap], "frames": [0, k],
                        "t_start": float(t[0]), "t_end": float(t[k]), "duration_s": float(t[k] - t[0])}
    if np.any(trail > max_gap):
        k = int(last.min())
        out["end"] = {"angles": [n for n, x in zip(names, trail) if x > max_gap], "frames": [k, t.size - 1],
                      "t_start": float(t[k]), "t_end": float(t[-1]), "duration_s": float(t[-1] - t[k])}
    return out


def _end_message(which: str, e: dict, max_gap: float, n_names: int) -> str:
    who = "every angle" if len(e["angles"]) == n_names else ", ".join(e["angles"])
    a, b = e["frames"]
    where = "first" if which == "start" else "last"
    return (f"{who}: no valid sample over the recording's {where} {e['duration_s']:.3f} s (frames {a} to {b}, "
            f"t = {e['t_start']:.3f} to {e['t_end']:.3f} s): an untracked {which} longer than max_gap = {max_gap:g} s, "
            f"which is never bridged; ends='trim' cuts the recording to where every angle is tracked")


def _gap_message(g: dict, max_gap: float, n_names: int) -> str:
    limit = (f"longer than max_gap = {max_gap:g} s ({max_gap * 30:.0f} frame periods at 30 Hz), which is "
             f"never interpolated across")
    if g["no_frames"]:
        return (f"frame {g['after']} (t = {g['t_end']:.3f} s) comes {g['duration_s']:.3f} s after frame "
                f"{g['before']} (t = {g['t_start']:.3f} s): a gap in the timestamps {limit}")
    who = "every angle" if len(g["angles"]) == n_names else ", ".join(g["angles"])
    return (f"{who}: no valid sample from frame {g['before']} (t = {g['t_start']:.3f} s) to frame {g['after']} "
            f"(t = {g['t_end']:.3f} s), {g['duration_s']:.3f} s: a gap {limit}")


def _condition_segment(t, q, valid, missing, names, r, qc, smoother):
    """Steps 1-2 on one segment: ``(frame times, knots (T, 3, n), fill info)``."""
    tf, qf, info = fill_gaps(t, q, valid, missing, names)
    qf = np.unwrap(qf, axis=0)
    knots = np.stack([kalman_ca(tf, qf[:, i], r[i], qc[i], smoother) for i in range(qf.shape[1])], axis=-1)
    return tf, knots, info


def grid_size(duration: float, rate: float) -> int:
    """Samples of the output grid ``t0 + k/rate`` over ``duration`` s: every step at or before
    the last frame (within 1e-9 of a step), the first frame included. A product too large to
    count samples in (above 2**53) is :class:`ConditioningError` naming both."""
    steps = float(duration) * float(rate)
    if not (np.isfinite(steps) and steps < 2.0**53):
        raise ConditioningError(f"rate = {rate:g} Hz over {duration:g} s gives {steps:.3g} output samples: too many "
                                f"to count (lower the rate)")
    return int(np.floor(steps + 1e-9)) + 1


def condition(t, q, valid=None, *, rate: float = 1000.0, missing: str = "interpolate",
              tuning: KalmanTuning | None = None, smoother: bool = True, names=None,
              max_gap: float = MAX_GAP, gaps: str = "refuse", ends: str = "refuse") -> Conditioned:
    """Steps 1–3: gaps, Kalman filtering/differentiation, C² resampling to ``rate`` Hz.

    Parameters
    ----------
    t : (T,) s frame times; q : (T, n) rad angles (NaN where invalid); valid : (T, n) bool
    rate : Hz, output rate (the controller's, e.g. 1000). The output grid is ``t[0] + k / rate``
        up to the last grid point at or before the last frame (the tail after it, less than one
        step, is not sampled: ``info["tail_s"]``); a rate that gives fewer than 2 samples over
        the recording is refused.
    missing : "interpolate" | "hold" | "drop" (see the module docstring)
    tuning : :class:`KalmanTuning` (default ``KalmanTuning()``); smoother : RTS smoothing
        (offline) or causal filter
    names : angle names for messages and ``info``
    max_gap : s, the longest interval without data that is bridged (:data:`MAX_GAP`)
    gaps : "refuse" | "hold", what a longer gap does (module docstring)
    ends : "refuse" | "trim", what an untracked start or end longer than ``max_gap`` does
        (module docstring; ``info["trimmed"]`` reports the kept range)

    Raises
    ------
    GapError
        A gap longer than ``max_gap`` with ``gaps="refuse"``, naming the frame and time.
    ConditioningError
        Bad arguments (naming them), a rate too low for two output samples, no valid sample.
    """
    rate = checks.number(rate, "rate", minimum=0.0, exclusive=True, error=ConditioningError)
    max_gap = checks.number(max_gap, "max_gap", minimum=0.0, exclusive=True, error=ConditioningError)
    if tuning is not None and not isinstance(tuning, KalmanTuning):
        raise ConditioningError(f"tuning must be a KalmanTuning(meas_std=..., q_c=...), got {type(tuning).__name__} "
                                f"{tuning!r}" + (" (KalmanTuning(**tuning) makes one from a dict)"
                                                 if isinstance(tuning, dict) else ""))
    if not isinstance(smoother, (bool, np.bool_)):
        raise ConditioningError(f"smoother must be True (RTS smoother) or False (causal filter), got {smoother!r}")
    if gaps not in GAP_POLICIES:
        raise ConditioningError(f"gaps must be one of {GAP_POLICIES}, got {gaps!r}")
    if missing not in MISSING_POLICIES:
        raise ConditioningError(f"missing must be one of {MISSING_POLICIES}, got {missing!r}")
    if ends not in END_POLICIES:
        raise ConditioningError(f"ends must be one of {END_POLICIES}, got {ends!r}")
    tuning = tuning or KalmanTuning()
    t, q, valid, names = _check_series(t, q, valid, names)
    n = q.shape[1]
    r, qc = tuning.arrays(n)
    gap_valid = np.repeat(valid.all(axis=1)[:, None], n, axis=1) if missing == "drop" else valid
    trimmed = None
    if missing != "drop" and gap_valid.any(axis=0).all():   # "drop" removes untracked ends itself (counted)
        sides = find_ends(t, gap_valid, max_gap, names)
        if (sides["start"] or sides["end"]) and ends == "refuse":
            which = "start" if sides["start"] else "end"
            raise GapError(_end_message(which, sides[which], max_gap, n))
        if sides["start"] or sides["end"]:
            a, b = sides["keep"]
            if b - a < 1:
                raise ConditioningError(f"ends='trim' leaves {max(b - a + 1, 0)} frame(s): no two frames where every "
                                        f"angle has been tracked")
            trimmed = {"frames": [a, b], "t_start": float(t[a]), "t_end": float(t[b]),
                       "cut_start_s": float(t[a] - t[0]), "cut_end_s": float(t[-1] - t[b]),
                       "angles": sorted({nm for side in ("start", "end") if sides[side]
                                         for nm in sides[side]["angles"]}, key=names.index)}
            t, q, valid, gap_valid = t[a:b + 1], q[a:b + 1], valid[a:b + 1], gap_valid[a:b + 1]
    found = find_gaps(t, gap_valid, max_gap, names)
    if found and gaps == "refuse":
        raise GapError(_gap_message(found[0], max_gap, n))
    # segments: the frames between the gaps (a segment without two frames, or without a valid
    # sample of some angle, is held over as part of the gap around it)
    bounds = [(0 if i == 0 else found[i - 1]["after"], found[i]["before"] if i < len(found) else t.size - 1)
              for i in range(len(found) + 1)]
    segs = []
    for a, b in bounds:
        idx = np.arange(a, b + 1)
        if idx.size >= 2 and (missing != "drop" or valid[idx].all(axis=1).sum() >= 2) and valid[idx].any(axis=0).all():
            segs.append(idx)
    if not segs:
        raise ConditioningError(f"no stretch of at least two frames with every angle valid between the gaps "
                                f"longer than max_gap = {max_gap:g} s")
    parts, fill = [], {"filled": {nm: 0 for nm in names}, "dropped_frames": 0}
    for idx in segs:
        tf, knots, inf = _condition_segment(t[idx], q[idx], valid[idx], missing, names, r, qc, smoother)
        if parts:   # the same turn as the segment before: the held value and the resume compare
            prev = parts[-1][1][-1, 0]
            knots[:, 0] += 2 * np.pi * np.round((prev - knots[0, 0]) / (2 * np.pi))
        parts.append((tf, knots))
        for nm in names:
            fill["filled"][nm] += inf["filled"][nm]
        fill["dropped_frames"] += inf["dropped_frames"]
    t0, t1 = parts[0][0][0], parts[-1][0][-1]
    N = grid_size(t1 - t0, rate)
    if N < 2:
        raise ConditioningError(f"rate = {rate:g} Hz gives {N} output sample over the recording's {t1 - t0:.6g} s "
                                f"(first to last frame); at least 2 are needed: rate >= {1.0 / (t1 - t0):.6g} Hz")
    t_out = t0 + np.arange(N) / rate
    if len(parts) == 1:
        tf, knots = parts[0]
        qo, qdo, qddo = quintic_resample(tf, knots, t_out)
    else:
        qo, qdo, qddo = np.empty((N, n)), np.zeros((N, n)), np.zeros((N, n))
        for s, (tf, knots) in enumerate(parts):
            inside = (t_out >= tf[0]) & (t_out <= tf[-1])
            qo[inside], qdo[inside], qddo[inside] = quintic_resample(tf, knots, t_out[inside])
            end = parts[s + 1][0][0] if s + 1 < len(parts) else np.inf
            held = (t_out > tf[-1]) & (t_out < end)
            qo[held] = knots[-1, 0]          # hold the last filtered value, at rest
    held_gaps = []
    for s in range(len(parts) - 1):
        (ta, ka), (tb, kb) = parts[s], parts[s + 1]
        a, b = int(segs[s][-1]), int(segs[s + 1][0])
        held_gaps.append({"before": a, "after": b, "t_start": float(ta[-1]), "t_end": float(tb[0]),
                          "duration_s": float(tb[0] - ta[-1]),
                          "angles": sorted({nm for g in found if a <= g["before"] < b or a < g["after"] <= b
                                            for nm in g["angles"]}, key=names.index),
                          "resume_step": dict(zip(names, (kb[0, 0] - ka[-1, 0]).tolist()))})
    t_frames = np.concatenate([p[0] for p in parts])
    knots = np.concatenate([p[1] for p in parts])
    info = {"policy": missing, "filled": fill["filled"], "dropped_frames": fill["dropped_frames"]}
    info.update({
        "rate": float(rate), "frames": int(t_frames.size), "smoother": bool(smoother),
        "tail_s": float(max(t1 - t_out[-1], 0.0)),
        "meas_std": r.tolist(), "q_c": qc.tolist(), "names": names,
        "max_abs_qd": dict(zip(names, np.max(np.abs(qdo), axis=0).tolist())),
        "max_abs_qdd": dict(zip(names, np.max(np.abs(qddo), axis=0).tolist())),
        "max_step": dict(zip(names, (np.max(np.abs(np.diff(qo, axis=0)), axis=0) if N > 1 else np.zeros(n)).tolist())),
        "gaps": {"policy": gaps, "max_gap_s": float(max_gap), "held": held_gaps,
                 "segments": [[float(p[0][0]), float(p[0][-1])] for p in parts]},
        "n_gaps_held": len(held_gaps), "continuous": not held_gaps, "ends": ends, "trimmed": trimmed,
    })
    return Conditioned(t_out, qo, qdo, qddo, t_frames, knots, info)
