"""Exercise 06 (design): the funnel's decay rate for a deadline (paper eq. (26)–(29)).

Do not change the name, the inputs or the output of this function: the notebook's
``check(...)`` cell and the instructor's grader call it by keyword, with your own specification
(``admit_course.grading.problems.my_problem("ex06_funnel.funnel_rate")``).

The funnel ``ρ(t) = (ρ0 − ρ∞) e^{−l t} + ρ∞`` (eq. 26) with the transformation of eq. (28) keeps
the error inside ``(−σρ, ρ)`` or ``(−ρ, σρ)`` (depending on the sign of e(0)): whatever that
sign, what the funnel *guarantees* about ``|e|`` at time ``t`` is the wider of the two sides.
A requirement says: from ``deadline`` on, the guaranteed ``|e|`` is at most ``e_max``. Return
the *slowest* decay rate ``l`` (1/s) that meets it — a faster funnel than needed asks for larger
torques at the start.
"""
from __future__ import annotations

__all__ = ["funnel_rate"]


def funnel_rate(rho0, rho_inf, sigma, e_max, deadline):
    """The smallest ``l`` (1/s) with ``max(1, σ) ρ(t) <= e_max`` for all ``t >= deadline``.

    Returns ``0.0`` if the funnel meets the requirement without decaying.

    Raises
    ------
    ValueError
        If a value is not finite, ``0 < ρ∞ < ρ0`` or ``σ > 0`` or ``deadline > 0`` fails, or the
        requirement cannot be met (``max(1, σ) ρ∞ >= e_max``).
    """
    # BEGIN SOLUTION
    import math

    r0, ri, s, em, td = (float(v) for v in (rho0, rho_inf, sigma, e_max, deadline))
    if not all(math.isfinite(v) for v in (r0, ri, s, em, td)):
        raise ValueError("rho0, rho_inf, sigma, e_max and deadline must be finite")
    if not (0 < ri < r0) or s <= 0 or td <= 0:
        raise ValueError("need 0 < rho_inf < rho0, sigma > 0 and deadline > 0")
    far = max(1.0, s)
    if far * ri >= em:
        raise ValueError(f"max(1, sigma) rho_inf = {far * ri:g} >= e_max = {em:g}: no funnel meets it")
    if far * r0 <= em:
        return 0.0
    # ρ decreases, so the requirement binds at t = deadline: far ((ρ0 − ρ∞) e^{−l t_d} + ρ∞) = e_max
    return math.log((r0 - ri) / (em / far - ri)) / td
    # END SOLUTION
