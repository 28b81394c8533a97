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
    # BEGIN SOLUTION
    e_q = np.asarray(e_q, dtype=float)
    eta = np.asarray(eta, dtype=float)
    qd_d = np.asarray(qd_d, dtype=float)
    k1 = np.asarray(k1, dtype=float)
    if e_q.ndim != 1:
        raise ValueError(f"e_q must have shape (n,), got {e_q.shape}")
    n = e_q.shape[0]
    for name, arr in (("eta", eta), ("qd_d", qd_d)):
        if arr.shape != (n,):
            raise ValueError(f"{name} must have shape ({n},), got {arr.shape}")
    if k1.shape not in ((), (n,)):
        raise ValueError(f"k1 must be a scalar or have shape ({n},), got {k1.shape}")
    rho, rho_dot = float(rho), float(rho_dot)
    for name, arr in (("e_q", e_q), ("eta", eta), ("qd_d", qd_d), ("k1", k1),
                      ("rho", rho), ("rho_dot", rho_dot)):
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"{name} must be finite")
    if rho <= 0:
        raise ValueError(f"rho must be > 0, got {rho}")
    if np.any(k1 <= 0):
        raise ValueError("k1 must be > 0")
    # eq. (31)
    return -k1 * rho * eta + qd_d + (rho_dot / rho) * e_q
    # END SOLUTION
