"""Exercise 03 (derive): the Riccati gain of an observer of a hand's force, in closed form.

Do not change the name, the inputs or the output of this function, nor the symbols below: the
notebook's ``check(...)`` cell and the instructor's grader call it with your own handle
(``admit_course.grading.problems.my_problem("ex03_riccati_symbolic.closed_form_gain")``) and
compare your expressions, in these symbols, with sympy.

Your observer estimates the force ``f`` (N) a person applies at a handle ``ℓ = lever_cm / 100``
m from the joint, along a direction that either accelerates the joint (``direction = +1``:
``ṗ = u + ℓ f``) or resists it (``direction = −1``: ``ṗ = u − ℓ f``, the paper's sign of
eq. 11), with the force modelled as ``ḟ = a f + w_f`` (eq. 10's torque model, for the force).
State ``x = [p, f]``: ``A = [[0, direction·ℓ], [0, a]]``, ``C = [1, 0]``, ``Q = diag(0, q)``,
``R = r``. Warm-up 03.a solves the filter ARE (eq. 16) numerically; here you solve it by hand
(or with sympy): write ``P = [[p1, p2], [p2, p3]]``, take the three scalar equations of
``A P + P Aᵀ − P Cᵀ R⁻¹ C P + Q = 0``, eliminate ``p2, p3``, and pick the root for which ``P`` is
positive definite. For the paper's case (``ℓ = 1``, ``direction = −1``) and ``a = 0`` the answer
is the familiar ``L = [√2 ω, −ω²]``, ``ω = (q/r)^(1/4)``.
"""
from __future__ import annotations

import sympy as sp

__all__ = ["closed_form_gain", "a", "q", "r"]

#: the force model's rate (eq. 10, for the force): a stable model, a < 0, 1/s
a = sp.Symbol("a", negative=True)
#: noise intensities: q of w_f, r of the momentum measurement
q, r = sp.symbols("q r", positive=True)


def closed_form_gain(lever_cm, direction):
    """The gain ``L = P Cᵀ R⁻¹ = [L1, L2]`` (eq. 15) of the filter ARE (eq. 16), in closed form.

    Parameters
    ----------
    lever_cm : int
        The handle's distance from the joint, cm (``ℓ = lever_cm / 100`` m; keep it exact:
        ``sp.Rational(lever_cm, 100)``).
    direction : int
        ``+1`` if the force accelerates the joint (``ṗ = u + ℓ f``), ``−1`` if it resists it.

    Returns
    -------
    (L1, L2) : tuple of sympy expressions
        In the module's symbols ``a`` (< 0), ``q``, ``r`` (> 0) only; ``L1`` (1/s) on the
        momentum, ``L2`` (N per kg m²/s, per s) on the force. Any form equal to the solution is
        accepted (the grader asks sympy whether the difference simplifies to 0).
    """
    # BEGIN SOLUTION
    # With b = direction * lever: (1,1): 2 b p2 - p1^2/r = 0; (1,2): b p3 + a p2 - p1 p2/r = 0;
    # (2,2): 2 a p3 - p2^2/r + q = 0. With L1 = p1/r, p2 = r L1^2/(2 b), and eliminating p3:
    # (L1^2/2 - a L1)^2 = b^2 q/r; P > 0 takes L1^2/2 - a L1 = +|b| sqrt(q/r).
    ell = sp.Rational(int(lever_cm), 100)
    b = int(direction) * ell
    L1 = a + sp.sqrt(a**2 + 2 * ell * sp.sqrt(q / r))
    L2 = L1**2 / (2 * b)                   # = p2 / r
    return L1, L2
    # END SOLUTION
