"""Exercise 07: the desired joint velocity of the controller, eq. (31) (paper §III-A).

Do not change the name, the inputs or the output of this function: the notebook's
``check(...)`` cell and the instructor's grader call it by keyword.

With ``q̇ = v^d`` the normalised error ``x = e_q/ρ`` obeys ``ẋ = −k1 η`` (differentiate
``x`` and substitute eq. (31)), so ``η`` decays: this is why eq. (31) has its three terms.
"""
from __future__ import annotations

import numpy as np

__all__ = ["desired_velocity"]


def desired_velocity(e_q, eta, rho, rho_dot, qd_d, k1):
    """Desired joint velocity ``v^d = −k1 ρ η + q̇_d + (ρ̇/ρ) e_q``, eq. (31).

    Parameters
    ----------
    e_q : (n,) array_like
        Tracking error ``q − q_d``, rad.
    eta : (n,) array_like
        Transformed error ``η`` (eq. 30).
    rho, rho_dot : float
        ``ρ(t)`` (rad, > 0) and its time derivative (rad/s).
    qd_d : (n,) array_like
        Desired joint velocity ``q̇_d``, rad/s.
    k1 : (n,) array_like or float
        Gains > 0 (one per joint, or one for all), 1/s.

    Returns
    -------
    (n,) ndarray
        ``v^d``, rad/s.

    Raises
    ------
    ValueError
        If the shapes disagree, a value is not finite, ``rho <= 0`` or a ``k1 <= 0``.
    """
    raise NotImplementedError("desired_velocity: your solution goes here (see the docstring)")
