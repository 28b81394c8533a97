"""Short, self-contained simulations the exercises' checks run (and students use to explore).

Each is plain numpy, deterministic (seeded), and independent of the rest of the package, so a
check gives the same verdict whatever the course's own simulation code does. Results are cached
(the same arguments give the same, shared, arrays: do not modify them):

- :func:`funnel_run` — one joint under the prescribed-performance velocity law of eqs. (26)–(31)
  with a velocity loop, for the tuning exercise (:data:`TUNING_SPEC`, :func:`tuning_report`);
- :func:`admittance_step_response` — the mass–damper–spring of eq. (19) driven by a constant
  torque, sampled exactly (matrix exponential), for the design exercise;
- :func:`observer_data` — measured momentum and input of a two-joint arm with a known external
  torque, for the observer exercise;
- :func:`friction_run` — a no-contact run of a two-joint arm with joint friction and a momentum
  observer built on the frictionless model: its residual, for the identification exercise.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass, replace

import numpy as np

__all__ = ["FunnelPlant", "TUNING_PLANT", "TUNING_SPEC", "funnel_run", "tuning_report",
           "tuning_problems", "admittance_step_response", "settling_time", "observer_data",
           "observer_reference_run", "friction_run", "friction_torque"]


# ----------------------------------------------------------------------------- tuning
@dataclass(frozen=True)
class FunnelPlant:
    """One joint ``J q̈ = τ − b q̇ − d`` regulated to ``q_d = 0`` from ``q(0) = e0``.

    The controller: ``ρ(t)`` of eq. (26) with ``ρ0`` and the student's ``ρ∞, p``; ``η = P(e/ρ)``
    (eq. 28 corrected, σ, the near bound on the overshoot side: ``s = −sign(e0)``);
    ``v^d = −k1 ρ η + (ρ̇/ρ) e`` (eq. 31 with ``q̇_d = 0``); ``τ = −k2 (q̇ − v^d)``. The load ``d``
    (N m) is unknown to the controller.
    """

    J: float = 0.4        # kg m²
    b: float = 0.5        # N m s/rad
    d: float = 0.6        # N m, constant load
    k2: float = 20.0      # N m s/rad, velocity-loop gain
    e0: float = 0.2       # rad, initial error
    rho0: float = 0.3     # rad
    sigma: float = 5.0
    T: float = 3.0        # s
    dt: float = 1e-3      # s


#: the plant of the tuning exercise (the hidden checks also use variations of it)
TUNING_PLANT = FunnelPlant()

#: what a 3 s run must meet (see :func:`tuning_report`)
TUNING_SPEC = {
    "settling_time_s": 0.8,       # |e| <= 5 % of |e0| from then on
    "overshoot_pct": 5.0,         # past zero, % of |e0|
    "max_abs_torque_nm": 30.0,
    "steady_max_abs_error_rad": 0.006,   # max |e| over t >= 1.5 s
    "guaranteed_bound_rad": 0.010,       # max(1, sigma) * rho_inf: what the funnel guarantees
}

#: allowed ranges of the tuning parameters (anything outside is not simulated)
TUNING_RANGES = {"rho_inf": (1e-5, 0.29), "p": (1e-3, 50.0), "k1": (1e-3, 200.0)}


@functools.lru_cache(maxsize=256)
def funnel_run(rho_inf: float, p: float, k1: float, plant: FunnelPlant = TUNING_PLANT) -> dict:
    """Simulate the loop (explicit Euler at ``plant.dt``); arrays ``t, e, tau, lo, hi``.

    ``inside`` is False from the first sample on or outside the funnel (then the error is
    clipped into it to keep the transformation defined, and the run continues).
    """
    rho_inf, p, k1 = float(rho_inf), float(p), float(k1)
    n = int(round(plant.T / plant.dt))
    dt, sigma, e0 = plant.dt, plant.sigma, plant.e0
    s = -1.0 if e0 > 0 else 1.0
    lo_f, hi_f = (-sigma, 1.0) if s > 0 else (-1.0, sigma)
    q, w = e0, 0.0
    E, TAU, LO, HI = (np.empty(n + 1) for _ in range(4))
    outside = 0
    for k in range(n + 1):
        t = k * dt
        a = (plant.rho0 - rho_inf) * math.exp(-p * t)
        rho, rhod = a + rho_inf, -p * a
        e = q
        y = s * e / rho
        if not (-sigma < y < 1.0):
            outside += 1
            y = min(max(y, -sigma + 1e-9), 1.0 - 1e-9)
        eta = s * math.log((y + sigma) / (sigma * (1.0 - y)))
        vd = -k1 * rho * eta + rhod / rho * e
        tau = -plant.k2 * (w - vd)
        E[k], TAU[k], LO[k], HI[k] = e, tau, lo_f * rho, hi_f * rho
        if not (math.isfinite(tau) and abs(tau) < 1e9):
            E[k:], TAU[k:] = np.nan, np.nan
            outside += n + 1 - k
            break
        acc = (tau - plant.b * w - plant.d) / plant.J
        w += dt * acc
        q += dt * w
    return {"t": np.arange(n + 1) * dt, "e": E, "tau": TAU, "lo": LO, "hi": HI,
            "samples_outside": int(outside), "e0": e0, "sigma": sigma, "rho_inf": rho_inf}


def settling_time(t, e, ref: float, band: float = 0.05) -> float:
    """First time from which ``|e| <= band |ref|`` for good (``inf`` if the last sample is out)."""
    t, e = np.asarray(t, float), np.asarray(e, float)
    out = np.nonzero(~(np.abs(e) <= band * abs(ref)))[0]
    if out.size == 0:
        return float(t[0])
    if out[-1] == e.size - 1:
        return math.inf
    return float(t[out[-1] + 1])


def tuning_report(run: dict) -> dict:
    """The quantities :data:`TUNING_SPEC` bounds, for one :func:`funnel_run`."""
    t, e, e0 = run["t"], run["e"], run["e0"]
    finite = bool(np.all(np.isfinite(e)) and np.all(np.isfinite(run["tau"])))
    steady = t >= 1.5
    return {
        "samples_outside": run["samples_outside"],
        "settling_time_s": settling_time(t, e, e0) if finite else math.inf,
        "overshoot_pct": (100.0 * max(0.0, float(np.max(-np.sign(e0) * e))) / abs(e0)) if finite else math.inf,
        "max_abs_torque_nm": float(np.max(np.abs(run["tau"]))) if finite else math.inf,
        "steady_max_abs_error_rad": float(np.max(np.abs(e[steady]))) if finite else math.inf,
        "guaranteed_bound_rad": max(1.0, run["sigma"]) * run["rho_inf"],
    }


def tuning_problems(gains, plant: FunnelPlant = TUNING_PLANT, spec: dict = TUNING_SPEC) -> list[str]:
    """What the gains ``(rho_inf, p, k1)`` fail of ``spec`` on ``plant`` (empty: all met)."""
    try:
        vals = [float(v) for v in np.asarray(gains, dtype=float).ravel()]
    except (TypeError, ValueError):
        return [f"expected three numbers (rho_inf, p, k1), got {str(gains)[:100]}"]
    if len(vals) != 3:
        return [f"expected three numbers (rho_inf, p, k1), got {len(vals)}"]
    problems = []
    for (name, (lo, hi)), v in zip(TUNING_RANGES.items(), vals):
        if not (lo <= v <= hi):
            problems.append(f"{name} = {v:g} outside [{lo:g}, {hi:g}]")
    if problems:
        return problems
    rep = tuning_report(funnel_run(*vals, plant=plant))
    if rep["samples_outside"]:
        problems.append(f"the error leaves the funnel ({rep['samples_outside']} samples)")
    for key, limit in spec.items():
        if not (rep[key] <= limit):
            problems.append(f"{key} = {rep[key]:.4g} > {limit:g}")
    return problems


# ----------------------------------------------------------------------------- design
def admittance_step_response(M_d: float, D_d: float, K_d: float, tau: float = 1.0,
                             T: float = 6.0, dt: float = 1e-3) -> tuple[np.ndarray, np.ndarray]:
    """``(t, e)`` of ``M_d ë + D_d ė + K_d e = τ`` from rest, sampled exactly every ``dt``."""
    import scipy.linalg

    A = np.array([[0.0, 1.0, 0.0], [-K_d / M_d, -D_d / M_d, tau / M_d], [0.0, 0.0, 0.0]])
    Phi = scipy.linalg.expm(A * dt)
    n = int(round(T / dt))
    x = np.array([0.0, 0.0, 1.0])
    e = np.empty(n + 1)
    for k in range(n + 1):
        e[k] = x[0]
        x = Phi @ x
    return np.arange(n + 1) * dt, e


# ----------------------------------------------------------------------------- observer data
_J2 = np.array([0.9, 0.35])       # kg m², the two joints' inertias
_G2 = np.array([6.0, 1.5])        # N m, gravity amplitude: G(q) = G2 sin(q)


@functools.lru_cache(maxsize=64)
def observer_data(seed: int = 0, T: float = 1.5, dt: float = 1e-3, t_push: float = 0.3,
                  push=(1.0, -0.5), drift: float = 0.0) -> dict:
    """A two-joint arm ``J q̈ = τ − G(q) − τ_ext`` tracking a sinusoid; what an observer measures.

    Returns ``p = J q̇`` and ``u = τ − G(q)`` (eq. 12 for decoupled joints) at every sample
    (N, 2), and the true ``tau_ext`` (N, 2): ``push`` from ``t_push`` on, plus
    ``drift · sin(2 t)`` on both joints.
    """
    rng = np.random.default_rng(seed)
    n = int(round(T / dt)) + 1
    amp, om, ph = rng.uniform(0.2, 0.5, 2), rng.uniform(1.0, 3.0, 2), rng.uniform(0, 2 * np.pi, 2)
    q = amp * np.sin(ph)
    w = amp * om * np.cos(ph)
    P, U, TE = np.empty((n, 2)), np.empty((n, 2)), np.empty((n, 2))
    push = np.asarray(push, float)
    for k in range(n):
        t = k * dt
        qd = amp * np.sin(om * t + ph)
        wd = amp * om * np.cos(om * t + ph)
        ad = -amp * om**2 * np.sin(om * t + ph)
        tau = _J2 * ad + 40.0 * (qd - q) + 8.0 * (wd - w) + _G2 * np.sin(q)
        tau_ext = (push if t >= t_push else 0.0) + drift * math.sin(2 * t)
        P[k], U[k], TE[k] = _J2 * w, tau - _G2 * np.sin(q), tau_ext
        acc = (tau - _G2 * np.sin(q) - tau_ext) / _J2
        w = w + dt * acc
        q = q + dt * w
    return {"t": np.arange(n) * dt, "p": P, "u": U, "tau_ext": TE, "dt": dt}


def observer_reference_run(p, u, L1, L2, a_tau, dt) -> np.ndarray:
    """τ̂ of the explicit-Euler observer (the exercise's documented step), from ``p̂ = p[0]``, ``τ̂ = 0``."""
    p, u = np.asarray(p, float), np.asarray(u, float)
    L1, L2, a_tau = (np.asarray(x, float) for x in (L1, L2, a_tau))
    p_hat, tau_hat = p[0].copy(), np.zeros(p.shape[1])
    out = np.zeros_like(p)
    for k in range(p.shape[0] - 1):
        innov = p[k] - p_hat
        p_hat, tau_hat = (p_hat + dt * (u[k] - tau_hat + L1 * innov),
                          tau_hat + dt * (a_tau * tau_hat + L2 * innov))
        out[k + 1] = tau_hat
    return out


# ----------------------------------------------------------------------------- friction
def friction_torque(qd, viscous, coulomb, v_s: float) -> np.ndarray:
    """``F_v q̇ + F_c tanh(q̇/v_s)`` (N, n), N m."""
    return np.asarray(viscous) * qd + np.asarray(coulomb) * np.tanh(qd / v_s)


@functools.lru_cache(maxsize=64)
def friction_run(viscous=(0.8, 0.3), coulomb=(0.5, 0.0), bias=(0.2, -0.1), v_s: float = 0.02,
                 seed: int = 0, T: float = 2.2, dt: float = 1e-3, observer_rate: float = 80.0,
                 noise: float = 0.01, every: int = 2, t_from: float = 0.2) -> dict:
    """A no-contact run of a two-joint arm with friction and a constant unknown load.

    The plant ``J q̈ = τ − τ_f(q̇) − b`` tracks a two-tone sinusoid under a PD law built on the
    frictionless, unloaded model; a first-order momentum observer (rate ``observer_rate``,
    1/s) on that model reports ``τ̂_ext`` — all model error, ``τ_f + b`` seen through the
    observer's lag, plus ``noise`` (N m, white). Returns the samples from ``t_from`` on, every
    ``every``-th: ``qd`` and ``residual`` (N, 2).
    """
    rng = np.random.default_rng(seed)
    n = int(round(T / dt)) + 1
    A1, A2 = rng.uniform(0.3, 0.6, 2), rng.uniform(0.05, 0.15, 2)
    w1, w2 = rng.uniform(1.5, 3.0, 2), rng.uniform(5.0, 8.0, 2)
    viscous, coulomb, bias = (np.asarray(x, float) for x in (viscous, coulomb, bias))
    q = np.zeros(2)
    w = A1 * w1 + A2 * w2
    p0 = _J2 * w
    integ = np.zeros(2)
    r = np.zeros(2)
    QD, R = np.empty((n, 2)), np.empty((n, 2))
    for k in range(n):
        t = k * dt
        qd_ref = A1 * w1 * np.cos(w1 * t) + A2 * w2 * np.cos(w2 * t)
        q_ref = A1 * np.sin(w1 * t) + A2 * np.sin(w2 * t)
        a_ref = -A1 * w1**2 * np.sin(w1 * t) - A2 * w2**2 * np.sin(w2 * t)
        tau = _J2 * a_ref + 60.0 * (q_ref - q) + 10.0 * (qd_ref - w)
        QD[k] = w
        R[k] = r + noise * rng.standard_normal(2)
        acc = (tau - friction_torque(w, viscous, coulomb, v_s) - bias) / _J2
        # observer (the model knows only J): ṙ = K (τ_ext − r), i.e. r = K (p0 + ∫(τ − r) dt − p)
        integ = integ + dt * (tau - r)
        w = w + dt * acc
        q = q + dt * w
        r = observer_rate * (p0 + integ - _J2 * w)
    keep = np.arange(n)[(np.arange(n) * dt >= t_from)][::every]
    return {"qd": QD[keep], "residual": R[keep], "v_s": v_s, "viscous": viscous,
            "coulomb": coulomb, "bias": bias}


def with_plant(**changes) -> FunnelPlant:
    """:data:`TUNING_PLANT` with some fields changed."""
    return replace(TUNING_PLANT, **changes)
