"""Exercise 06: the prescribed-performance funnel and the error transformation (paper §III-A).

The transformation follows the course's corrected eq. (28) (notebooks/ERRATA.md, E5.1).

Do not change the names, the inputs or the outputs of these functions: the notebook's
``check(...)`` cell and the instructor's grader call them by keyword.
"""
from __future__ import annotations

import numpy as np

__all__ = ["performance_bound", "transformed_error"]


def performance_bound(t, rho0, rho_inf, p):
    """The performance function ``ρ(t) = (ρ0 − ρ∞) e^{−p t} + ρ∞``, eq. (26).

    Parameters
    ----------
    t : array_like
        Times, s (any shape; ``t >= 0``).
    rho0, rho_inf : float
        Initial and final bound, rad; ``rho0 > rho_inf > 0``.
    p : float
        Convergence rate, 1/s; > 0.

    Returns
    -------
    ndarray
        ``ρ(t)``, rad, the shape of ``t`` (a 0-d array for a scalar ``t``).

    Raises
    ------
    ValueError
        If ``rho_inf <= 0``, ``rho0 <= rho_inf``, ``p <= 0``, or ``t`` is negative or not
        finite.
    """
    raise NotImplementedError("performance_bound: your solution goes here (see the docstring)")


def transformed_error(e, rho, sigma, positive):
    """Transformed error ``η = P(e / ρ)``, eqs. (28) and (30), corrected so that ``P(0) = 0``.

    ``P(x) = ln((x + σ) / (σ (1 − x)))`` if the initial error is positive, defined on
    ``−σ < x < 1``; ``P(x) = ln(σ (1 + x) / (σ − x))`` if it is negative, on ``−1 < x < σ``.

    As printed, eq. (28) lacks the factor σ (``P(0) = ±ln σ``), so driving η to 0 would not
    drive the error to 0 (errata E5.1); the derivative ``dP/dx``, and so the proof, is the
    same. The inverse is ``R(η) = σ (e^η − 1) / (1 + σ e^η)`` (positive case), eq. (27b)
    corrected likewise.

    Parameters
    ----------
    e : array_like
        Tracking errors ``e_q = q − q_d``, rad.
    rho : array_like
        The bound ``ρ(t)`` at the same instants (broadcast with ``e``), rad; > 0.
    sigma : float
        Overshoot ratio ``σ`` > 0.
    positive : bool
        ``True`` for the branch ``e_q(0) > 0``, ``False`` for ``e_q(0) < 0``.

    Returns
    -------
    ndarray
        ``η``, the broadcast shape of ``e`` and ``rho``.

    Raises
    ------
    ValueError
        If ``sigma <= 0``, ``rho <= 0``, a value is not finite, or an error is outside the
        funnel (where ``P`` is undefined: never a NaN or an infinity).
    """
    raise NotImplementedError("transformed_error: your solution goes here (see the docstring)")
