"""Exercise 02: the input of the generalized-momentum dynamics (paper §II-C).

Do not change the name, the inputs or the output of this function: the notebook's
``check(...)`` cell and the instructor's grader call it by keyword.

With ``p = M(q) q̇`` (eq. 5), eq. (4) ``M q̈ + C q̇ + G + τ_ext = τ`` and ``Ṁ = C + Cᵀ``
(eq. 8) give ``ṗ = u − τ_ext`` (eq. 11) with ``u = τ + Cᵀ q̇ − G`` (eq. 12): no joint
acceleration needed.
"""
from __future__ import annotations

import numpy as np

__all__ = ["momentum_input"]


def momentum_input(tau, C, qd, G):
    """The known input ``u`` of the momentum dynamics, eq. (12).

    Parameters
    ----------
    tau : (n,) array_like
        Applied joint torques, N m.
    C : (n, n) array_like
        Coriolis matrix ``C(q, q̇)`` (Christoffel form, so that ``Ṁ = C + Cᵀ``), N m s.
    qd : (n,) array_like
        Joint velocities, rad/s.
    G : (n,) array_like
        Gravity torques, N m.

    Returns
    -------
    (n,) ndarray
        ``u = τ + Cᵀ q̇ − G``, N m.

    Raises
    ------
    ValueError
        If the shapes are inconsistent (the message names the argument) or a value is not
        finite.
    """
    raise NotImplementedError("momentum_input: your solution goes here (see the docstring)")
