"""Tracking metrics of Experiment B (§IV-B of [1]): overshoot, settling, funnel violations.

All functions take the time grid ``t`` (N,) in s and the tracking error ``e = q − q_d``
(N, n) in rad and return one value per joint (n,).

Definitions (the paper names the quantities but does not define them for a tracking task):

* **settling time** (s, ±5 %): the first time ``t_s`` after which ``|e|`` stays within
  ``band × |e(0)|`` to the end of the run; ``nan`` if it never settles (or ``e(0) = 0``).
* **overshoot** (%, :func:`overshoot_pct`): the *transient* overshoot, the step-response notion
  adapted to tracking: the largest excursion of the error past zero, to the side opposite its
  initial value, relative to ``|e(0)|``,
  ``100 max(0, max_{t ≤ t_s}(−sign(e(0)) e(t))) / |e(0)|``, over ``t ≤ t_s`` (the settling
  time above, same ``band``; over the whole run if the error never settles). ``nan`` if
  ``e(0) = 0``.
* **strict overshoot** (%, :func:`overshoot_strict_pct`): the same maximum over the *whole* run.

Why two: after ``t_s`` the error is inside ``±band |e(0)|`` by definition, and on a *moving*
reference it keeps a small zero-mean ripple that crosses zero again and again (dozens of times
for the ungravitated ``e1`` of Experiment B, even with ideal frozen weights). Those crossings are
steady-state ripple, reported by ``steady_max_abs`` and by the strict overshoot, not the
transient overshoot a step response (and the paper's "no overshoot", a reading of its Fig. 11)
speaks of. For a step response whose first peak exceeds the band (e.g. a second-order system
with ζ < 0.69) both definitions coincide.

* **funnel violations**: samples with ``e`` on or outside the prescribed bounds, eqs.
  (26)–(29): ``(−σρ, ρ)`` for the case s = +1, ``(−ρ, σρ)`` for s = −1, the case per joint
  being the funnel's own (:meth:`~admit_course.control.performance.Funnel.signs` of e(0): as printed,
  s = sign(e(0)); with ``near="opposite"`` the other one) — the bounds the controller used.
* **steady max |e|** for ``t >= t_steady`` and the **RMS** error over the whole run.
"""
from __future__ import annotations

import numpy as np

from admit_course.control.performance import Funnel, funnel_bounds

__all__ = ["overshoot_pct", "overshoot_strict_pct", "overshoot_time", "zero_crossings", "settling_time",
           "funnel_violations", "steady_max_abs", "rms", "tracking_metrics"]


def _check(t, e):
    t = np.asarray(t, float)
    e = np.asarray(e, float)
    if e.ndim == 1:
        e = e[:, None]
    if t.ndim != 1 or e.shape[0] != t.size or t.size < 1:
        raise ValueError(f"t must be (N,) and e (N, n) with the same N, got {t.shape} and {e.shape}")
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(e))):
        raise ValueError("t and e must be finite")
    return t, e


def _peak_pct(e, mask) -> np.ndarray:
    """``100 max(0, max_{mask}(−sign(e0) e)) / |e0|`` per joint; ``mask`` (N, n) bool."""
    e0 = e[0]
    s = np.where(mask, -np.sign(e0) * e, -np.inf)
    with np.errstate(divide="ignore", invalid="ignore"):
        peak = np.maximum(0.0, s.max(axis=0))
        return np.where(e0 != 0, 100.0 * peak / np.abs(e0), np.nan)


def overshoot_strict_pct(t, e) -> np.ndarray:
    """Strict overshoot (%) per joint: the largest excursion past zero over the whole run.

    ``100 max(0, max_t(−sign(e(0)) e(t))) / |e(0)|``; ``nan`` if ``e(0) = 0`` (module docstring).
    """
    t, e = _check(t, e)
    return _peak_pct(e, np.ones(e.shape, bool))


def overshoot_pct(t, e, band: float = 0.05) -> np.ndarray:
    """Transient overshoot (%) per joint: as :func:`overshoot_strict_pct` over ``t ≤ t_s`` only.

    ``t_s`` is :func:`settling_time` with the same ``band``; the whole run if the error never
    settles. ``nan`` if ``e(0) = 0`` (module docstring).
    """
    t, e = _check(t, e)
    ts = settling_time(t, e, band)
    mask = t[:, None] <= np.where(np.isnan(ts), np.inf, ts)[None, :]
    return _peak_pct(e, mask)


def overshoot_time(t, e) -> np.ndarray:
    """Time (s) at which the *strict* overshoot (:func:`overshoot_strict_pct`) peaks; ``nan`` if there is none."""
    t, e = _check(t, e)
    s = -np.sign(e[0]) * e
    k = s.argmax(axis=0)
    peak = s[k, np.arange(e.shape[1])]
    return np.where((e[0] != 0) & (peak > 0), t[k], np.nan)


def zero_crossings(t, e, t_from: float | None = None) -> np.ndarray:
    """Number of sign changes of ``e`` per joint (over ``t >= t_from`` if given), int (n,).

    Exact zeros are skipped (a touch of zero is not a crossing).
    """
    t, e = _check(t, e)
    out = np.zeros(e.shape[1], dtype=int)
    m = np.ones(t.size, bool) if t_from is None else t >= t_from
    for j in range(e.shape[1]):
        s = np.sign(e[m, j])
        s = s[s != 0]
        out[j] = int(np.count_nonzero(s[1:] != s[:-1]))
    return out


def settling_time(t, e, band: float = 0.05) -> np.ndarray:
    """Settling time (s) to within ``band × |e(0)|`` per joint; ``nan`` if never settled."""
    t, e = _check(t, e)
    if not band > 0:
        raise ValueError(f"band must be > 0, got {band}")
    tol = band * np.abs(e[0])
    out = np.full(e.shape[1], np.nan)
    for j in range(e.shape[1]):
        if tol[j] == 0:
            continue
        outside = np.nonzero(np.abs(e[:, j]) > tol[j])[0]
        if outside.size == 0:
            out[j] = t[0]
        elif outside[-1] < t.size - 1:
            out[j] = t[outside[-1] + 1]
    return out


def funnel_violations(t, e, funnel: Funnel, sign=None) -> np.ndarray:
    """Number of samples per joint on or outside the prescribed bounds (int (n,))."""
    t, e = _check(t, e)
    sign = funnel.signs(e[0]) if sign is None else np.asarray(sign, float)
    lo, hi = funnel_bounds(funnel, t, sign)
    return ((e <= lo) | (e >= hi)).sum(axis=0)


def steady_max_abs(t, e, t_steady: float = 10.0) -> np.ndarray:
    """``max |e|`` over ``t >= t_steady`` per joint, rad."""
    t, e = _check(t, e)
    m = t >= t_steady
    if not np.any(m):
        raise ValueError(f"no samples with t >= t_steady = {t_steady} s (run ends at {t[-1]:g} s)")
    return np.abs(e[m]).max(axis=0)


def rms(t, e) -> np.ndarray:
    """Root-mean-square error per joint, rad."""
    t, e = _check(t, e)
    return np.sqrt((e**2).mean(axis=0))


def tracking_metrics(t, e, funnel: Funnel, tau=None, weight_norm=None, t_steady: float = 10.0,
                     band: float = 0.05) -> dict:
    """All metrics of Experiment B as a JSON-ready dict (lists per joint; ``nan`` → ``None``).

    ``overshoot_pct`` is the transient overshoot (up to the settling time),
    ``overshoot_strict_pct`` the whole-run one, ``overshoot_peak_time_s`` the time of the *strict*
    peak; ``zero_crossings`` counts sign changes over the run, ``zero_crossings_after_settling``
    over ``t >= t_s`` (``None`` for a joint that never settles).
    """
    def lst(x):
        return [None if not np.isfinite(v) else float(v) for v in np.atleast_1d(x)]

    t, e = _check(t, e)
    ts = settling_time(t, e, band)
    after = [None if np.isnan(ts[j]) else int(zero_crossings(t, e[:, j], t_from=ts[j])[0]) for j in range(ts.size)]
    out = {
        "funnel_violations": [int(v) for v in funnel_violations(t, e, funnel)],
        "overshoot_pct": lst(overshoot_pct(t, e, band)),
        "overshoot_strict_pct": lst(overshoot_strict_pct(t, e)),
        "overshoot_peak_time_s": lst(overshoot_time(t, e)),
        "zero_crossings": [int(v) for v in zero_crossings(t, e)],
        "zero_crossings_after_settling": after,
        "settling_time_s": lst(ts),
        "steady_max_abs_error_rad": lst(steady_max_abs(t, e, t_steady)),
        "rms_error_rad": lst(rms(t, e)),
    }
    if tau is not None:
        out["max_abs_torque_nm"] = lst(np.abs(np.asarray(tau, float)).max(axis=0))
    out["final_weight_norm"] = None if weight_norm is None else lst(np.asarray(weight_norm, float)[-1])
    return out
