"""Tracking metrics of Experiment B (§IV-B of [1]): overshoot, settling, ripple, funnel violations, weights.

All error functions take the time grid ``t`` (N,) in s and the tracking error ``e = q − q_d``
(N, n) in rad and return one value per joint (n,).

Definitions (the paper names the quantities but does not define them for a tracking task):

* **overshoot** (%, :func:`overshoot_pct`): the classic one, the largest excursion of the error
  past zero on the side opposite its initial value, over the whole run, relative to ``|e(0)|``:
  ``100 max(0, max_t(−sign(e(0)) e(t))) / |e(0)|``; 0 if the error never crosses zero, ``nan``
  if ``e(0) = 0``. A damped second-order step response with ζ = 0.75 reads 2.84 %, with
  ζ = 0.7 4.60 % (``100 exp(−πζ/√(1−ζ²))``), however small that is against a settling band.
  This is the quantity the paper reports for [49] (8.7 %, 10.9 %).
* **settling time** (s, :func:`settling_time`, ±``band``, 5 % by default): the first time
  ``t_s`` after which ``|e|`` stays within ``band × |e(0)|`` to the end of the run; ``nan`` if it
  never settles (or ``e(0) = 0``).
* **steady max |e|** (:func:`steady_max_abs`): ``max |e|`` over the steady window
  ``t >= t_steady`` (a time after every joint has settled): the ripple that an error tracking a
  moving reference keeps after settling, reported on its own. It may cross zero many times
  (:func:`zero_crossings`); each crossing counts in the overshoot above only if it goes further
  past zero than the transient did.
* **funnel violations**: samples with ``e`` on or outside the prescribed bounds, eqs.
  (26)–(29): ``(−σρ, ρ)`` for the case s = +1, ``(−ρ, σρ)`` for s = −1, the case per joint
  being the funnel's own (:meth:`~admit_course.control.performance.Funnel.signs` of e(0): as printed,
  s = sign(e(0)); with ``near="opposite"`` the other one) — the bounds the controller used.
  :func:`violated_bound` says which bound an error left by.
* the **RMS** error over the whole run.
* **weight growth** (:func:`weight_growth`): how much the norm of the learned weights still
  grows over the last part of a run, relative to its value where that part starts — a weight law
  that has stopped drifting grows by little there, one without a leak keeps growing.
"""
from __future__ import annotations

import numpy as np

from admit_course.control.performance import Funnel, funnel_bounds

__all__ = ["overshoot_pct", "overshoot_strict_pct", "overshoot_time", "zero_crossings", "settling_time",
           "funnel_violations", "violated_bound", "steady_max_abs", "rms", "weight_growth", "tracking_metrics"]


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


def overshoot_pct(t, e) -> np.ndarray:
    """Overshoot (%) per joint: the largest excursion of ``e`` past zero, on the side opposite
    ``e(0)``, over the whole run, in % of ``|e(0)|`` (module docstring).

    ``100 max(0, max_t(−sign(e(0)) e(t))) / |e(0)|``: 0 if the error never crosses zero, ``nan``
    if ``e(0) = 0``.
    """
    t, e = _check(t, e)
    e0 = e[0]
    with np.errstate(divide="ignore", invalid="ignore"):
        peak = np.maximum(0.0, (-np.sign(e0) * e).max(axis=0))
        return np.where(e0 != 0, 100.0 * peak / np.abs(e0), np.nan)


#: the same function under the name exercise 08's checks call it by
overshoot_strict_pct = overshoot_pct


def overshoot_time(t, e) -> np.ndarray:
    """Time (s) at which the overshoot (:func:`overshoot_pct`) peaks; ``nan`` if there is none."""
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


def violated_bound(t, e, funnel: Funnel, sign=None) -> list:
    """Which bound each joint's error left the funnel by: ``"rho"`` (the near bound ρ(t)),
    ``"sigma*rho"`` (the far bound σρ(t)), ``"both"``, or ``None`` (inside throughout).

    The near bound is the one on the side ``s = +1`` → upper, ``s = −1`` → lower (eq. 29:
    ``(−σρ, ρ)`` for s = +1, ``(−ρ, σρ)`` for s = −1), the case ``s`` being the funnel's own.
    """
    t, e = _check(t, e)
    sign = funnel.signs(e[0]) if sign is None else np.asarray(sign, float)
    lo, hi = funnel_bounds(funnel, t, sign)
    out = []
    for j in range(e.shape[1]):
        low, high = bool(np.any(e[:, j] <= lo[:, j])), bool(np.any(e[:, j] >= hi[:, j]))
        near, far = (high, low) if sign[j] > 0 else (low, high)
        out.append("both" if near and far else "rho" if near else "sigma*rho" if far else None)
    return out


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


def weight_growth(t, weight_norm, last: float = 0.25) -> np.ndarray:
    """Relative growth (n,) of the weight norm over the last ``last`` fraction of a run.

    ``(max_{t >= t_a} ‖Ŵ_j‖ − ‖Ŵ_j(t_a)‖) / ‖Ŵ_j(t_a)‖`` with ``t_a`` the start of that part
    (``t_a = t_0 + (1 − last)(t_end − t_0)``): 0 for a norm that only falls or stays, 0.1 for
    one that rises by 10 % of its value; ``inf`` for a norm that rises from exactly 0.
    """
    t = np.asarray(t, float)
    w = np.asarray(weight_norm, float)
    w = w[:, None] if w.ndim == 1 else w
    if t.ndim != 1 or w.shape[0] != t.size or t.size < 2:
        raise ValueError(f"t must be (N,) with N >= 2 and weight_norm (N, n), got {t.shape} and {w.shape}")
    if not 0 < last < 1:
        raise ValueError(f"last must be a fraction in (0, 1), got {last}")
    if not np.all(np.isfinite(w)):
        return np.full(w.shape[1], np.inf)
    k = int(np.searchsorted(t, t[0] + (1.0 - last) * (t[-1] - t[0])))
    start, peak = w[k], w[k:].max(axis=0)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(start > 0, (peak - start) / np.where(start > 0, start, 1.0),
                        np.where(peak > 0, np.inf, 0.0))


def tracking_metrics(t, e, funnel: Funnel, tau=None, weight_norm=None, t_steady: float = 10.0,
                     band: float = 0.05) -> dict:
    """All metrics of Experiment B as a JSON-ready dict (lists per joint; ``nan`` → ``None``).

    ``overshoot_pct`` is the classic overshoot over the whole run (:func:`overshoot_pct`),
    ``overshoot_peak_time_s`` when it peaks; ``steady_max_abs_error_rad`` the ripple after
    settling (``t >= t_steady``); ``zero_crossings`` counts sign changes over the run,
    ``zero_crossings_after_settling`` over ``t >= t_s`` (``None`` for a joint that never settles);
    ``violated_bound`` which funnel bound each joint left by (:func:`violated_bound`). With
    ``weight_norm``: ``final_weight_norm``, ``max_weight_norm`` and ``weight_growth_last_quarter``
    (:func:`weight_growth`).
    """
    def lst(x):
        return [None if not np.isfinite(v) else float(v) for v in np.atleast_1d(x)]

    t, e = _check(t, e)
    ts = settling_time(t, e, band)
    after = [None if np.isnan(ts[j]) else int(zero_crossings(t, e[:, j], t_from=ts[j])[0]) for j in range(ts.size)]
    out = {
        "funnel_violations": [int(v) for v in funnel_violations(t, e, funnel)],
        "violated_bound": violated_bound(t, e, funnel),
        "overshoot_pct": lst(overshoot_pct(t, e)),
        "overshoot_peak_time_s": lst(overshoot_time(t, e)),
        "zero_crossings": [int(v) for v in zero_crossings(t, e)],
        "zero_crossings_after_settling": after,
        "settling_time_s": lst(ts),
        "steady_max_abs_error_rad": lst(steady_max_abs(t, e, t_steady)),
        "rms_error_rad": lst(rms(t, e)),
    }
    if tau is not None:
        out["max_abs_torque_nm"] = lst(np.abs(np.asarray(tau, float)).max(axis=0))
    if weight_norm is None:
        out["final_weight_norm"] = out["max_weight_norm"] = out["weight_growth_last_quarter"] = None
    else:
        w = np.asarray(weight_norm, float)
        out["final_weight_norm"] = lst(w[-1])
        out["max_weight_norm"] = lst(w.max(axis=0))
        g = weight_growth(t, w)
        out["weight_growth_last_quarter"] = [None if np.isnan(v) else float(v) for v in g]
    return out
