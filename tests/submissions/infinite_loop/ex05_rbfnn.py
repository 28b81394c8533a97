"""Exercise 05: the Gaussian RBF basis and one σ-modification weight update (paper §II-E, §III-B).

Signs follow the course's corrected control law (notebooks/ERRATA.md, E5.4 and E5.5).

Do not change the names, the inputs or the outputs of these functions: the notebook's
``check(...)`` cell and the instructor's grader call them by keyword.
"""
from __future__ import annotations

import numpy as np

__all__ = ["gaussian_basis", "weight_update"]


def gaussian_basis(z, centres, widths):
    """Gaussian basis vector ``S(z)``, eq. (21).

    ``s_i(z) = exp(−(z − u_i)ᵀ (z − u_i) / σ_i²)`` for ``i = 1 … l``.

    Parameters
    ----------
    z : (m,) array_like
        Network input.
    centres : (l, m) array_like
        Centres ``u_i``, one per row.
    widths : (l,) array_like
        Widths ``σ_i`` (the paper calls them variances), > 0.

    Returns
    -------
    (l,) ndarray
        ``S(z)``, each entry in ``[0, 1]`` (1 at a centre; far away it may underflow to 0).

    Raises
    ------
    ValueError
        If the shapes disagree, a value is not finite, or a width is <= 0.
    """
    while True:  # never returns
        pass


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
    while True:  # never returns
        pass
