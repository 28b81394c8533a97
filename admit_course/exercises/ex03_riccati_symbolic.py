"""Exercise 03 (derive): the Riccati gain of one joint in closed form, with ``A_τ = a ≠ 0``.

Do not change the name or the output of this function, nor the symbols below: the notebook's
``check(...)`` cell and the instructor's grader call it and compare your expressions, in these
symbols, with sympy.

For one joint, ``A = [[0, −1], [0, a]]``, ``C = [1, 0]``, ``Q = diag(0, q)``, ``R = r``
(eqs. 13, 17). Warm-up 03.a solves the filter ARE (eq. 16) numerically; here you solve it by
hand (or with sympy): write ``P = [[p1, p2], [p2, p3]]``, take the three scalar equations of
``A P + P Aᵀ − P Cᵀ R⁻¹ C P + Q = 0``, eliminate ``p2, p3``, and pick the root for which ``P`` is
positive definite. For ``a = 0`` the answer is the familiar ``L = [√2 ω, −ω²]``, ``ω = (q/r)^(1/4)``.
"""
from __future__ import annotations

import sympy as sp

__all__ = ["closed_form_gain", "a", "q", "r"]

#: the joint's entry of A_τ (eq. 10): a stable model of the torque, a < 0
a = sp.Symbol("a", negative=True)
#: noise intensities: q of w_τ (eq. 10), r of the momentum measurement
q, r = sp.symbols("q r", positive=True)


def closed_form_gain():
    """The gain ``L = P Cᵀ R⁻¹ = [L1, L2]`` (eq. 15) of the filter ARE (eq. 16), in closed form.

    Returns
    -------
    (L1, L2) : tuple of sympy expressions
        In the module's symbols ``a`` (< 0), ``q``, ``r`` (> 0) only; ``L1`` (1/s) on the
        momentum, ``L2`` (N m per kg m²/s, per s; negative) on the torque. Any form equal to the
        solution is accepted (the grader asks sympy whether the difference simplifies to 0).
    """
    # BEGIN SOLUTION
    # (1,1): -2 p2 - p1^2/r = 0; (1,2): -p3 + a p2 - p1 p2/r = 0; (2,2): 2 a p3 - p2^2/r + q = 0.
    # With L1 = p1/r: (L1^2/2 - a L1)^2 = q/r, and P > 0 takes L1^2/2 - a L1 = +sqrt(q/r).
    L1 = a + sp.sqrt(a**2 + 2 * sp.sqrt(q / r))
    L2 = -L1**2 / 2                     # = p2 / r
    return L1, L2
    # END SOLUTION
