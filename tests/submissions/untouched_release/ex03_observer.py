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
    raise NotImplementedError("riccati_gain: your solution goes here (see the docstring)")
