"""Exercise 03 (tune): the Riccati weight that gives an observer its rise time (eqs. (15)–(17)).

Do not change the name, the inputs or the output of this function: the notebook's
``check(...)`` cell and the instructor's grader call it by keyword, with your own specification
(``admit_course.grading.problems.my_problem("ex03_weights.riccati_weights")``).

One joint's momentum observer with ``A_τ = 0`` (the state ``[p, τ_ext]``, ``A = [[0, −1],
[0, 0]]``, ``C = [1, 0]``, process noise ``Q = diag(0, Q_τ)``, measurement noise ``R = r``).
Choose ``Q_τ`` so that, after a step of the external torque at ``t = 0`` (observer and plant at
rest, no other input), the estimate ``τ̂_ext`` first reaches 90 % of the step at exactly
``rise_time``. The larger ``Q_τ/R``, the faster — and the noisier — the estimate: a designer picks
the slowest observer that still meets the deadline. The check solves the Riccati equation with
scipy and simulates the step.
"""
from __future__ import annotations

__all__ = ["riccati_weights"]


def riccati_weights(rise_time, r):
    """``Q_τ`` (the weight of the torque's random walk) for a 90 % rise at ``rise_time``.

    Parameters
    ----------
    rise_time : float
        Time to 90 % of a step, s; > 0.
    r : float
        Measurement-noise weight ``R``; > 0.

    Returns
    -------
    float
        ``Q_τ`` (> 0).

    Raises
    ------
    ValueError
        If ``rise_time`` or ``r`` is not finite and > 0.
    """
    # BEGIN SOLUTION
    import math

    from scipy.optimize import brentq

    tr, r = float(rise_time), float(r)
    if not (math.isfinite(tr) and tr > 0 and math.isfinite(r) and r > 0):
        raise ValueError(f"rise_time and r must be finite and > 0, got {tr}, {r}")
    # the poles are a Butterworth pair at ω = (Q_τ/R)^(1/4); the estimate of a step is the
    # step response of ω²/(s² + √2 ω s + ω²), a function of ω t only
    z = 1 / math.sqrt(2)
    wd = math.sqrt(1 - z * z)

    def y(x):
        return 1 - math.exp(-z * x) * (math.cos(wd * x) + z / wd * math.sin(wd * x))

    x90 = brentq(lambda x: y(x) - 0.9, 0.5, 3.0, xtol=1e-14)   # first crossing (y rises till ~4.4)
    w = x90 / tr
    return r * w**4
    # END SOLUTION
