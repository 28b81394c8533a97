"""Exercise 05: the Gaussian RBF basis, the σ-modification weight update, and its leak gain (paper §II-E, §III-B).

Signs follow the course's corrected control law (notebooks/ERRATA.md, E5.4 and E5.5).

Do not change the names, the inputs or the outputs of these functions: the notebook's
``check(...)`` cell and the instructor's grader call them by keyword.
"""
from __future__ import annotations

import numpy as np

__all__ = ["gaussian_basis", "weight_update", "smallest_leak"]


def gaussian_basis(z, centres, widths):
    """Gaussian basis vector ``S(z)``, eq. (21).

    ``s_i(z) = exp(−(z − u_i)ᵀ (z − u_i) / b_i²)`` for ``i = 1 … l``.

    Parameters
    ----------
    z : (m,) array_like
        Network input.
    centres : (l, m) array_like
        Centres ``u_i``, one per row.
    widths : (l,) array_like
        Widths ``b_i`` (the paper writes σ_i and calls them variances), > 0.

    Returns
    -------
    (l,) ndarray
        ``S(z)``, each entry in ``[0, 1]`` (1 at a centre; far away it may underflow to 0).

    Raises
    ------
    ValueError
        If the shapes disagree, a value is not finite, or a width is <= 0.
    """
    # BEGIN SOLUTION
    z = np.asarray(z, dtype=float)
    centres = np.asarray(centres, dtype=float)
    widths = np.asarray(widths, dtype=float)
    if z.ndim != 1:
        raise ValueError(f"z must have shape (m,), got {z.shape}")
    if centres.ndim != 2 or centres.shape[1] != z.shape[0]:
        raise ValueError(f"centres must have shape (l, {z.shape[0]}), got {centres.shape}")
    if widths.shape != (centres.shape[0],):
        raise ValueError(f"widths must have shape ({centres.shape[0]},), got {widths.shape}")
    for name, arr in (("z", z), ("centres", centres), ("widths", widths)):
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"{name} must be finite")
    if np.any(widths <= 0):
        raise ValueError("widths must be > 0")
    d2 = np.sum((centres - z) ** 2, axis=1)
    # eq. (21)
    return np.exp(-d2 / widths**2)
    # END SOLUTION


def weight_update(W, S, e_v, theta, gamma, dt):
    """One explicit Euler step of the σ-modification law for ``Ŵ_G``, eq. (40), corrected.

    ``Ŵ_next = Ŵ − dt · Θ (S e_vᵀ + γ Ŵ)``.

    The course's torque law adds the network's estimate, ``τ = −k2 e_v + … + Ŵ_Gᵀ S + …``
    (eq. 35 corrected, errata E5.4); for that sign the cross term of V̇ cancels only with the
    regressor term of eq. (40) negated (errata E5.5, notebook 07). The σ-modification term
    ``−Θ γ Ŵ`` is as printed: it pulls the weights toward 0.

    Parameters
    ----------
    W : (l, n) array_like
        Current weights ``Ŵ`` (one column per joint).
    S : (l,) array_like
        Basis vector ``S(z)``.
    e_v : (n,) array_like
        Velocity error ``e_v = q̇ − v^d``, rad/s.
    theta : float
        Learning gain ``Θ`` > 0.
    gamma : float
        σ-modification gain ``γ`` > 0.
    dt : float
        Time step, s; > 0.

    Returns
    -------
    (l, n) ndarray
        The updated weights.

    Raises
    ------
    ValueError
        If the shapes disagree, a value is not finite, or ``theta``, ``gamma`` or ``dt``
        is <= 0.
    """
    # BEGIN SOLUTION
    W = np.asarray(W, dtype=float)
    S = np.asarray(S, dtype=float)
    e_v = np.asarray(e_v, dtype=float)
    if W.ndim != 2:
        raise ValueError(f"W must have shape (l, n), got {W.shape}")
    if S.shape != (W.shape[0],):
        raise ValueError(f"S must have shape ({W.shape[0]},), got {S.shape}")
    if e_v.shape != (W.shape[1],):
        raise ValueError(f"e_v must have shape ({W.shape[1]},), got {e_v.shape}")
    for name, arr in (("W", W), ("S", S), ("e_v", e_v)):
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"{name} must be finite")
    for name, val in (("theta", theta), ("gamma", gamma), ("dt", dt)):
        if not np.isfinite(val) or val <= 0:
            raise ValueError(f"{name} must be > 0, got {val}")
    # eq. (40), corrected (errata E5.5): dW/dt = -Theta (S e_v^T + gamma W)
    return W - dt * theta * (np.outer(S, e_v) + gamma * W)
    # END SOLUTION


def smallest_leak(S, e_v, theta, W_max, T):
    """The smallest σ-modification gain ``γ`` that keeps ``‖Ŵ‖`` within ``W_max`` for ``T`` s.

    The arm is held still at one pose, so the regressor ``S`` is constant, and the velocity
    sensor has a constant offset, so the velocity error the law sees is a constant ``e_v`` that
    no learning removes. From ``Ŵ(0) = 0`` the law of eq. (40) (corrected, as
    :func:`weight_update`) is stepped at 1 kHz (``dt = 1e-3`` s) for ``T`` s. Without the leak
    (``γ = 0``) the weights grow without bound; return the smallest ``γ`` for which the largest
    Frobenius norm ``‖Ŵ‖`` over the run is at most ``W_max`` (your numbers:
    ``my_problem("ex05_rbfnn.smallest_leak")``).

    Parameters
    ----------
    S : (l,) array_like
        The basis vector ``S(z)`` at the pose.
    e_v : (n,) array_like
        The velocity error's offset, rad/s.
    theta : float
        Learning gain ``Θ`` > 0.
    W_max : float
        The bound on ``‖Ŵ‖`` (Frobenius norm).
    T : float
        s, the run's length.

    Returns
    -------
    float
        ``γ`` > 0.
    """
    # BEGIN SOLUTION
    # Ŵ_k = -(S e_vᵀ / γ) (1 - (1 - dt Θ γ)^k): the norm rises monotonically to |S||e_v|/γ, so its
    # largest value is the one at the end of the run, and it falls as γ grows: solve for γ.
    from scipy.optimize import brentq

    S, e_v = np.asarray(S, dtype=float), np.asarray(e_v, dtype=float)
    dt = 1e-3
    N = int(round(float(T) / dt))
    steady = np.linalg.norm(S) * np.linalg.norm(e_v)

    def excess(gamma):
        return steady / gamma * (1.0 - (1.0 - dt * float(theta) * gamma) ** N) - float(W_max)

    return float(brentq(excess, 1e-9, 0.999 / (dt * float(theta)), xtol=1e-14, rtol=1e-12))
    # END SOLUTION
