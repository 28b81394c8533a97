"""Exercise 08 (tune): the funnel and the gain for a 3 s specification (paper §III-A).

Do not change the name, the inputs or the outputs of this function: the notebook's
``check(...)`` cell and the instructor's grader call it with your own joint
(``admit_course.grading.problems.my_problem("ex08_tuning.funnel_gains")``) and simulate the
loop with your numbers.

The loop is ``admit_course.grading.plants.funnel_run``: one joint (``J q̈ = τ − b q̇ − d``, your
inertia ``J`` and load ``d = load``, ``b = 0.5 N m s/rad``), regulated from your ``e(0) = e0`` by the course's control law — the funnel
``ρ(t)`` of eq. (26) from ``ρ0 = 0.3 rad`` with σ = 5, the transformed error of eq. (28), the
desired velocity of eq. (31) and a velocity loop ``τ = −k2 (q̇ − v^d)``. You choose ``ρ∞``, ``p``
and ``k1``. Over the 3 s run the loop must meet ``admit_course.grading.plants.TUNING_SPEC``:

- the error never leaves the funnel;
- the 5 % settling time in your window ``[settling_time − 0.05 s, settling_time]`` — fast
  enough, and no faster (a faster loop asks for more torque than the task needs) — and
  overshoot <= 5 % (of ``|e(0)|``);
- ``max |τ| <= 30 N m``;
- ``max |e| <= 6 mrad`` from 1.5 s on, and the funnel itself guarantees ``|e| < 10 mrad`` once
  it has closed (``max(1, σ) ρ∞ <= 10 mrad``).

``admit_course.grading.plants.tuning_problems((rho_inf, p, k1), plants.with_plant(J=J, d=load,
e0=e0))`` lists what a choice fails on your joint. The hidden checks run the same specification
on your joint 20 % heavier with a 20 % heavier load (settling within 0.8 s), and on your joint
with another window: a rule that finds the gains for a window, not one lucky triple, passes.
"""
from __future__ import annotations

__all__ = ["funnel_gains"]


def funnel_gains(J, load, e0, settling_time):
    """Your ``(rho_inf, p, k1)`` for your joint: rad, 1/s, 1/s (module docstring).

    Parameters
    ----------
    J : float
        kg m².
    load : float
        N m.
    e0 : float
        rad, the initial error.
    settling_time : float
        s, the end of your settling window (it starts 0.05 s earlier).
    """
    # BEGIN SOLUTION
    # settling needs k1 (the funnel alone, at p = 1, would take ln(0.3/(0.05 * 0.2)) ≈ 3.4 s);
    # the torque at t = 0 is k2 |v^d(0)| and grows with k1 and p; the load's steady error shrinks
    # as k1 grows; rho_inf <= 2 mrad for the guaranteed bound, and a slow p keeps the error off
    # the funnel's near bound while the loop is still moving. The settling time falls as k1
    # grows: bisect k1 onto the middle of the window.
    from scipy.optimize import brentq

    from admit_course.grading import plants

    plant = plants.with_plant(J=float(J), d=float(load), e0=float(e0))
    target = float(settling_time) - 0.025

    def late(k1):
        run = plants.funnel_run(0.001, 1.0, k1, plant)
        return plants.tuning_report(run)["settling_time_s"] - target

    k1 = brentq(late, 1.0, 12.0, xtol=1e-3)
    return 0.001, 1.0, round(k1, 3)
    # END SOLUTION
