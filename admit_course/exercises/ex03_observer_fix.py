"""Exercise 03 (diagnose): momentum observers whose estimates diverge (paper §II-C).

Do not change the names, the inputs or the outputs of these functions: the notebook's
``check(...)`` cells and the instructor's grader call them by keyword.

Two observers diverge here. :func:`observer_step` (an ungraded warm-up) fixes a colleague's
step that holds two mistakes. :func:`longest_period` (graded) diagnoses a second colleague's
observer whose step is right but whose control period is too long for its gain.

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

__all__ = ["observer_step", "longest_period"]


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


def longest_period(L1, L2, a_tau, dt):
    """The longest control period ``dt`` (s) at which the explicit-Euler observer converges.

    A second colleague runs the documented step (:func:`observer_step`, both updates from the
    values at the start of the step) with a hand-tuned gain ``L = [L1, L2]`` on a joint with the
    torque model ``a_τ`` at a period ``dt`` at which the estimate diverges (your numbers:
    ``my_problem("ex03_observer_fix.longest_period")``). The step is affine in ``(p̂, τ̂)``; the
    estimate converges for every period below the one you return and diverges for every
    period above it.

    Parameters
    ----------
    L1 : float
        1/s, the gain on the momentum, > 0.
    L2 : float
        N m/(kg m²/s)/s, the gain on the torque.
    a_tau : float
        1/s, the torque model's entry of ``A_τ``, <= 0.
    dt : float
        s, the colleague's period (the estimate diverges at it).

    Returns
    -------
    float
        The longest stable period, s.
    """
    # BEGIN SOLUTION
    # The estimation error x̃ = x - x̂ obeys x̃_next = (I + dt (A - L C)) x̃ (the data cancel), with
    # A - L C = [[-L1, -1], [-L2, a_tau]]. Explicit Euler is stable iff |1 + dt λ| < 1 for each
    # eigenvalue λ of A - L C (Re λ < 0), i.e. dt < -2 Re(λ) / |λ|².
    lam = np.linalg.eigvals(np.array([[-float(L1), -1.0], [-float(L2), float(a_tau)]]))
    return float(np.min(-2.0 * lam.real / np.abs(lam) ** 2))
    # END SOLUTION
