"""Exercise 08 (predict): the error a steady push leaves inside the funnel (eqs. (26)–(31)).

Do not change the name, the inputs or the output of this function: the notebook's
``check(...)`` cell and the instructor's grader call it by keyword, with your own loop
(``admit_course.grading.problems.my_problem("ex08_push.steady_error")``).

The loop of exercise 08.2 (``admit_course.grading.plants.funnel_run``): one joint
``J q̈ = τ − b q̇ − d`` regulated to zero from ``e(0) = e0`` by the funnel of eq. (26) (σ given,
the near bound ρ on the overshoot side: ``s = −sign(e0)``), the transformed error
``η = s·ln((y + σ)/(σ(1 − y)))`` with ``y = s e/ρ`` (eq. 28 corrected), the desired velocity
``v^d = −k1 ρ η + (ρ̇/ρ) e`` (eq. 31) and ``τ = −k2 (q̇ − v^d)``. A constant push (the load
``d = load``, N m) acts for good. Predict the error the loop settles at once the funnel has
closed to ``ρ∞`` — it is never zero, and your formula keeps it inside ``(−ρ∞, σρ∞)`` or
``(−σρ∞, ρ∞)`` however hard the push: say why. The check simulates the loop.
"""
from __future__ import annotations

__all__ = ["steady_error"]


def steady_error(rho_inf, k1, k2, load, sigma, e0):
    """The steady error ``e(∞)``, rad (signed).

    Raises
    ------
    ValueError
        If a value is not finite, ``rho_inf``, ``k1``, ``k2`` or ``sigma`` is not > 0, or
        ``e0 == 0``.
    """
    # BEGIN SOLUTION
    import math

    ri, k1, k2, d, sg, e0 = (float(v) for v in (rho_inf, k1, k2, load, sigma, e0))
    if not all(math.isfinite(v) for v in (ri, k1, k2, d, sg, e0)):
        raise ValueError("all inputs must be finite")
    if min(ri, k1, k2, sg) <= 0 or e0 == 0:
        raise ValueError("rho_inf, k1, k2 and sigma must be > 0, e0 != 0")
    s = -1.0 if e0 > 0 else 1.0
    # at rest: q̇ = 0, ρ̇ = 0, so τ = d (the joint's balance) and τ = k2 v^d = −k1 k2 ρ∞ η
    eta = -d / (k1 * k2 * ri)
    # invert eq. (28): s η = ln((y + σ)/(σ(1 − y)))  ⇒  y = σ (e^{sη} − 1)/(1 + σ e^{sη})
    x = math.exp(s * eta)
    y = sg * (x - 1.0) / (1.0 + sg * x)
    return s * ri * y
    # END SOLUTION
