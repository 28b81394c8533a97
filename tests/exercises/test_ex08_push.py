"""Public test of exercise 08 (predict), ``admit_course/exercises/ex08_push.py``.

On the student's own loop: ``admit_course.grading.plants.funnel_run`` (explicit Euler, 1 ms) for
6 s with ``ρ0 = 0.3 rad``, ``p = 2 1/s``; the mean error over the last second against the
prediction, within 2 % (plus 20 µrad). Points: 4.
"""
import numpy as np

from admit_course.grading import plants
from admit_course.grading.cases import Case, pytest_tests, satisfies
from admit_course.grading.problems import problem

EX = "ex08_push.steady_error"


def simulated_steady(rho_inf, k1, k2, load, sigma, e0):
    plant = plants.with_plant(d=load, k2=k2, e0=e0, sigma=sigma, T=6.0)
    run = plants.funnel_run(rho_inf, 2.0, k1, plant)
    return float(np.mean(run["e"][-1000:])), run["samples_outside"]


def settles_there(inp, out):
    got = float(np.asarray(out, dtype=float).ravel()[0])
    e_ss, outside = simulated_steady(**{k: inp[k] for k in ("rho_inf", "k1", "k2", "load", "sigma", "e0")})
    if outside:
        return "the simulated loop left its funnel: no steady error to compare"
    if not (abs(got - e_ss) <= 0.02 * abs(e_ss) + 2e-5):
        return f"predicted {got * 1e3:.4f} mrad, the loop settles at {e_ss * 1e3:.4f} mrad"
    return None


CASES = [
    Case(EX, "your loop: the predicted steady error against a 6 s simulation", 4,
         lambda: [problem(EX)], satisfies(settles_there), kind="correct"),
]

test_public = pytest_tests(CASES)
