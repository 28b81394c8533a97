"""Exercise 03 (diagnose): a momentum observer whose estimate diverges (paper §II-C).

Do not change the name, the inputs or the outputs of this function: the notebook's
``check(...)`` cell and the instructor's grader call it by keyword.

For one joint, the observer of eq. (14) with ``x̂ = [p̂, τ̂]``, ``A = [[0, −1], [0, a_τ]]``,
``C = [1, 0]`` and the gain ``L = [L1, L2]`` of eq. (15) reads::

    dp̂/dt = u − τ̂ + L1 (p − p̂)          (eq. 11: ṗ = u − τ_ext, plus the correction)
    dτ̂/dt = a_τ τ̂ + L2 (p − p̂)

with ``p = M q̇`` the measured momentum (eq. 5) and ``u`` the input of eq. (12). With the
Riccati gain ``L2 < 0`` (warm-up 03.a: for ``a_τ = 0``, ``L = [√2 ω, −ω²]``).

:func:`_observer_step_as_given` is a colleague's explicit-Euler step of it. Run it on
``admit_course.grading.plants.observer_data()`` with ``admit_course.grading.drivers.observer_run``
(the notebook shows how): the estimate diverges. It holds **two** mistakes; either one alone
makes the observer unstable. Find them, then write the corrected step in :func:`observer_step`.
"""
from __future__ import annotations

import numpy as np

__all__ = ["observer_step"]


def _observer_step_as_given(p_hat, tau_hat, p, u, L1, L2, a_tau, dt):
    """The colleague's version (diverges; do not edit it, fix it in :func:`observer_step`)."""
    innovation = p_hat - p
    p_hat_next = p_hat + dt * (u - tau_hat + L1 * innovation)
    tau_hat_next = tau_hat + dt * a_tau * tau_hat + L2 * innovation
    return p_hat_next, tau_hat_next


def observer_step(p_hat, tau_hat, p, u, L1, L2, a_tau, dt):
    """One explicit-Euler step of the per-joint momentum observer (module docstring).

    Both updates use the values at the start of the step::

        p̂_next = p̂ + dt (u − τ̂ + L1 (p − p̂))
        τ̂_next = τ̂ + dt (a_τ τ̂ + L2 (p − p̂))

    Parameters
    ----------
    p_hat, tau_hat : (n,) array_like
        The observer's state: estimated momentum (kg m²/s) and external torque (N m).
    p, u : (n,) array_like
        Measured momentum ``p = M q̇`` (kg m²/s) and the input ``u`` of eq. (12) (N m).
    L1, L2 : (n,) array_like
        Gains of eq. (15) per joint (1/s and N m/(kg m²/s)·1/s; ``L2`` is negative).
    a_tau : (n,) array_like
        Entries of ``A_τ`` (1/s), ``<= 0``.
    dt : float
        Step, s; > 0.

    Returns
    -------
    (p_hat_next, tau_hat_next) : tuple of (n,) ndarray

    Raises
    ------
    ValueError
        If the shapes differ, a value is not finite, ``dt <= 0`` or an ``a_tau > 0``.
    """
    # BEGIN SOLUTION
    arrs = {}
    for name, v in (("p_hat", p_hat), ("tau_hat", tau_hat), ("p", p), ("u", u), ("L1", L1),
                    ("L2", L2), ("a_tau", a_tau)):
        v = np.asarray(v, dtype=float)
        if v.ndim != 1:
            raise ValueError(f"{name} must have shape (n,), got {v.shape}")
        if not np.all(np.isfinite(v)):
            raise ValueError(f"{name} must be finite")
        arrs[name] = v
    if len({v.shape for v in arrs.values()}) != 1:
        raise ValueError("p_hat, tau_hat, p, u, L1, L2, a_tau must share one shape")
    if np.any(arrs["a_tau"] > 0):
        raise ValueError("a_tau must be <= 0")
    dt = float(dt)
    if not np.isfinite(dt) or dt <= 0:
        raise ValueError(f"dt must be > 0, got {dt}")
    # the innovation is measured minus predicted (the given code had it reversed), and every
    # derivative is multiplied by dt (the given code forgot it on L2's term)
    innovation = arrs["p"] - arrs["p_hat"]
    p_next = arrs["p_hat"] + dt * (arrs["u"] - arrs["tau_hat"] + arrs["L1"] * innovation)
    tau_next = arrs["tau_hat"] + dt * (arrs["a_tau"] * arrs["tau_hat"] + arrs["L2"] * innovation)
    return p_next, tau_next
    # END SOLUTION
