"""Exercise 08 (tune): the funnel and the gain for a 3 s specification (paper §III-A).

Do not change the name, the inputs or the outputs of this function: the notebook's
``check(...)`` cell and the instructor's grader call it with your own joint and funnel
(``admit_course.grading.problems.my_problem("ex08_tuning.funnel_gains")``) and simulate the
loop with your numbers.

The loop is ``admit_course.grading.plants.funnel_run``: one joint (``J q̈ = τ − b q̇ − d``, your
inertia ``J`` and load ``d = load``, ``b = 0.5 N m s/rad``), regulated from your ``e(0) = e0`` by
the course's control law — the funnel ``ρ(t)`` of eq. (26) from your ``ρ0`` with your ratio σ
(near bound ``ρ`` on the overshoot side, far bound ``σ ρ`` on the side of ``e(0)``), the
transformed error of eq. (28), the desired velocity of eq. (31) and your drive's velocity loop
``τ = −k2 (q̇ − v^d)``. You choose ``ρ∞``, ``p`` and ``k1``. Over the 3 s run the loop must meet
``admit_course.grading.plants.TUNING_SPEC``:

- the error never leaves the funnel;
- the 5 % settling time in your window ``[settling_time − 0.05 s, settling_time]`` — fast
  enough, and no faster (a faster loop asks for more torque than the task needs) — and
  overshoot <= 5 % (of ``|e(0)|``);
- ``max |τ| <= 30 N m``;
- ``max |e| <= 6 mrad`` from 1.5 s on, and the funnel itself guarantees ``|e| < 10 mrad`` once
  it has closed (``max(1, σ) ρ∞ <= 10 mrad``).

``admit_course.grading.plants.tuning_problems((rho_inf, p, k1), plants.with_plant(J=J, k2=k2,
d=load, e0=e0, rho0=rho0, sigma=sigma))`` lists what a choice fails on your joint. The hidden
checks run the same specification, in your window, on your joint 20 % heavier with a 20 %
heavier load, and on your joint with another window: a rule that finds the gains for a window
with room on both sides, not one lucky triple, passes.
"""
from __future__ import annotations

__all__ = ["funnel_gains"]


def funnel_gains(J, k2, load, e0, rho0, sigma, settling_time):
    """Your ``(rho_inf, p, k1)`` for your joint: rad, 1/s, 1/s (module docstring).

    Parameters
    ----------
    J : float
        kg m².
    k2 : float
        N m s/rad, your drive's velocity-loop gain.
    load : float
        N m.
    e0 : float
        rad, the initial error.
    rho0 : float
        rad, the funnel's start ``ρ(0)``.
    sigma : float
        The funnel's ratio σ (far bound over near bound), > 0.
    settling_time : float
        s, the end of your settling window (it starts 0.05 s earlier).
    """
    # BEGIN SOLUTION
    # Near e = 0 the transformed error is eta ≈ (1 + 1/sigma) e / rho, so the position loop's rate
    # is about (1 + 1/sigma) k1: the same k1 settles a sigma = 0.5 funnel three times faster than
    # a sigma = 5 one. The torque at t = 0 is about k2 (k1 + p) |e0|; the load's steady error
    # shrinks as k1 grows; rho_inf = 1 mrad keeps the guaranteed bound inside 10 mrad for every
    # sigma <= 10, and p = 2 closes the funnel to a few mrad by 1.5 s without a large rho_dot/rho
    # term at the start. The settling time falls as k1 grows: bisect k1 onto the window's middle.
    from scipy.optimize import brentq

    from admit_course.grading import plants

    plant = plants.with_plant(J=float(J), k2=float(k2), d=float(load), e0=float(e0),
                              rho0=float(rho0), sigma=float(sigma))
    target = float(settling_time) - 0.025

    def late(k1):
        run = plants.funnel_run(0.001, 2.0, k1, plant)
        return plants.tuning_report(run)["settling_time_s"] - target

    k1 = brentq(late, 0.3, 20.0, xtol=1e-3)
    return 0.001, 2.0, round(k1, 3)
    # END SOLUTION
