"""Exercise 03: the Riccati gain of the momentum observer for one joint (paper §II-C).

Do not change the name, the inputs or the outputs of this function: the notebook's
``check(...)`` cell and the instructor's grader call it by keyword.

For one joint the state ``x = [p, τ_ext]`` of eq. (13) has
``A = [[0, -1], [0, a_τ]]``, ``C = [1, 0]``, ``Q = diag(0, q_τ)`` (eq. 17) and ``R = r``.
"""
from __future__ import annotations

import numpy as np

__all__ = ["riccati_gain"]


def riccati_gain(a_tau, q_tau, r):
    """Observer gain ``L`` and Riccati solution ``P`` for one joint, eqs. (15)–(17).

    Parameters
    ----------
    a_tau : float
        The joint's entry of ``A_τ`` in eq. (10), 1/s; ``0`` (random walk) or negative.
    q_tau : float
        Variance intensity of ``w_τ`` (eq. 10), N² m²/s; must be > 0.
    r : float
        Measurement-noise intensity ``R_c`` of the momentum, (N m s)² s; must be > 0.

    Returns
    -------
    L : (2,) ndarray
        ``L = P Cᵀ R⁻¹`` (eq. 15), the gains on ``p`` (1/s) and on ``τ_ext`` (1/s²·N m s).
    P : (2, 2) ndarray
        The symmetric positive-definite solution of the filter ARE (eq. 16)
        ``A P + P Aᵀ − P Cᵀ R⁻¹ C P + Q = 0``.

    Raises
    ------
    ValueError
        If ``a_tau > 0`` or is not finite, or ``q_tau <= 0`` or ``r <= 0``.
    """
    # BEGIN SOLUTION
    a, q, rr = float(a_tau), float(q_tau), float(r)
    if not np.isfinite(a) or a > 0:
        raise ValueError(f"a_tau must be <= 0 (random walk or stable), got {a_tau}")
    if not np.isfinite(q) or q <= 0:
        raise ValueError(f"q_tau must be > 0, got {q_tau}")
    if not np.isfinite(rr) or rr <= 0:
        raise ValueError(f"r must be > 0, got {r}")
    # eq. (16) is the dual of a control ARE; its stabilising solution spans the stable
    # invariant subspace of the Hamiltonian [[A^T, -C^T R^-1 C], [-Q, -A]] (as in scipy).
    A = np.array([[0.0, -1.0], [0.0, a]])
    Cm = np.array([[1.0, 0.0]])
    Q = np.diag([0.0, q])
    H = np.block([[A.T, -Cm.T @ Cm / rr], [-Q, -A]])
    w, V = np.linalg.eig(H)
    stable = V[:, np.real(w) < 0]
    P = np.real(stable[2:, :] @ np.linalg.inv(stable[:2, :]))
    P = 0.5 * (P + P.T)
    # eq. (15): L = P C^T R^-1
    L = (P @ Cm.T / rr).ravel()
    return L, P
    # END SOLUTION
