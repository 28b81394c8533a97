"""How a torque estimate is scored against the truth: the benchmark's metrics, one definition each.

Every function takes the sample times ``t`` (N,), the estimate ``tau_hat`` and the true external
torque ``tau`` (N, n), N m, and returns per-joint values (NaN-free: a metric that does not apply
to a joint is ``None``).

* :func:`rms_error` — root mean square of ``τ̂ − τ`` over the samples of a window, N m.
* :func:`rise_time` — 90 % rise time of a step: the time from the step at ``t_step`` until the
  estimate first covers 90 % of the step, i.e. ``(τ̂(t) − τ₋) / (τ(t) − τ₋) >= 0.9`` with ``τ₋``
  the true torque before the step and ``τ(t)`` the true torque at the same instant (on a moving
  arm the pushed joint's torque changes with the posture), s; ``None`` if it never does.
* :func:`steady_error` — the steady-state error: ``|mean(τ̂ − τ)| / |mean(τ)|`` over the steady
  window, in %; ``None`` for a joint whose mean torque there is below ``min_torque``.
* :func:`detection_threshold` — the threshold on the alarm statistic ``s_k = max_j |τ̂_kj|`` that
  a fraction ``false_alarm`` of the samples of a no-contact run exceeds (its ``1 − false_alarm``
  quantile): a per-sample false-alarm rate.
* :func:`alarm_rate` — the fraction of the samples of a window whose statistic exceeds a threshold
  (the false-alarm rate on a no-contact run; the detection probability during a push).
"""
from __future__ import annotations

import numpy as np

__all__ = ["rms_error", "rise_time", "steady_error", "alarm_statistic", "detection_threshold", "alarm_rate",
           "smallest_detected"]


def _window(t, t0: float, t1: float) -> np.ndarray:
    w = (t >= t0) & (t < t1)
    if not w.any():
        raise ValueError(f"the window [{t0:g}, {t1:g}) s holds no sample of the run (t in [{t[0]:g}, {t[-1]:g}] s)")
    return w


def rms_error(t, tau_hat, tau, t0: float = -np.inf, t1: float = np.inf) -> list[float]:
    """``sqrt(mean((τ̂ − τ)²))`` per joint over ``t0 <= t < t1``, N m."""
    w = _window(np.asarray(t), t0, t1)
    e = np.asarray(tau_hat)[w] - np.asarray(tau)[w]
    return np.sqrt(np.mean(e**2, axis=0)).tolist()


def rise_time(t, tau_hat, tau, t_step: float, min_torque: float) -> list:
    """90 % rise time (s) per joint of the estimate after a step of the true torque at ``t_step``
    (module docstring); ``None`` for a joint whose step is smaller than ``min_torque``."""
    t, tau_hat, tau = np.asarray(t), np.asarray(tau_hat), np.asarray(tau)
    before = tau[t < t_step]
    pre = before[-1] if before.size else np.zeros(tau.shape[1])
    after = t >= t_step
    out = []
    for j in range(tau.shape[1]):
        size = tau[after, j] - pre[j]
        if abs(size[0]) < min_torque:
            out.append(None)
            continue
        with np.errstate(divide="ignore", invalid="ignore"):
            frac = (tau_hat[after, j] - pre[j]) / size
        hit = np.flatnonzero(np.abs(size) >= min_torque)
        hit = hit[frac[hit] >= 0.9]
        out.append(float(t[after][hit[0]] - t_step) if hit.size else None)
    return out


def steady_error(t, tau_hat, tau, steady: tuple[float, float], min_torque: float) -> list:
    """``100 |mean(τ̂ − τ)| / |mean(τ)|`` per joint over the steady window, %."""
    w = _window(np.asarray(t), *steady)
    ref = np.asarray(tau)[w].mean(axis=0)
    err = (np.asarray(tau_hat)[w] - np.asarray(tau)[w]).mean(axis=0)
    return [None if abs(r) < min_torque else float(100.0 * abs(e) / abs(r)) for e, r in zip(err, ref)]


def alarm_statistic(tau_hat) -> np.ndarray:
    """``s_k = max_j |τ̂_kj|`` (N,), N m: an alarm is raised when it exceeds the threshold."""
    return np.max(np.abs(np.asarray(tau_hat)), axis=1)


def detection_threshold(t, tau_hat, false_alarm: float, t0: float) -> float:
    """The ``1 − false_alarm`` quantile of :func:`alarm_statistic` over the no-contact run's samples
    with ``t >= t0`` (after the observer's start), N m."""
    if not 0.0 < false_alarm < 1.0:
        raise ValueError(f"false_alarm must be a fraction in (0, 1), got {false_alarm!r}")
    s = alarm_statistic(np.asarray(tau_hat)[_window(np.asarray(t), t0, np.inf)])
    return float(np.quantile(s, 1.0 - false_alarm))


def alarm_rate(t, tau_hat, threshold: float, t0: float, t1: float = np.inf) -> float:
    """Fraction of the samples with ``t0 <= t < t1`` whose statistic exceeds ``threshold``."""
    s = alarm_statistic(np.asarray(tau_hat)[_window(np.asarray(t), t0, t1)])
    return float(np.mean(s > threshold))


def smallest_detected(magnitudes, probabilities, required: float = 0.5):
    """The smallest push magnitude whose detection probability is at least ``required`` and stays
    so for every larger magnitude of the sweep (``None`` if none is)."""
    order = np.argsort(magnitudes)
    m, pd = np.asarray(magnitudes, float)[order], np.asarray(probabilities, float)[order]
    ok = pd >= required
    for i in range(m.size):
        if ok[i:].all():
            return float(m[i])
    return None
