"""Public test of exercise 06 (design), ``admit_course/exercises/ex06_funnel.py``.

On the student's own requirement: the rate is compared with the root, found by brentq, of
``max(1, σ) ρ(deadline) − e_max`` (ρ evaluated by ``admit_course.control.performance.Funnel``),
within 1e-6 relative; the funnel with the answer meets the requirement at the deadline (1e-9)
and one 0.1 % slower does not. Points: 3 + 1.
"""
import numpy as np
from scipy.optimize import brentq

from admit_course.control.performance import Funnel
from admit_course.grading.cases import Case, close, pytest_tests, satisfies
from admit_course.grading.problems import problem

EX = "ex06_funnel.funnel_rate"


def guaranteed(l, rho0, rho_inf, sigma, t):
    f = Funnel(rho0=rho0, rho_inf=rho_inf, p=l, sigma=sigma)
    return max(1.0, sigma) * float(f.rho(t))


def oracle(rho0, rho_inf, sigma, e_max, deadline):
    if guaranteed(1e-12, rho0, rho_inf, sigma, deadline) <= e_max:
        return 0.0
    return brentq(lambda l: guaranteed(l, rho0, rho_inf, sigma, deadline) - e_max, 1e-9, 1e4,
                  xtol=1e-14, rtol=1e-14)


def slowest(inp, out):
    l = float(np.asarray(out, dtype=float).ravel()[0])
    args = (inp["rho0"], inp["rho_inf"], inp["sigma"])
    if not (guaranteed(max(l, 1e-12), *args, inp["deadline"]) <= inp["e_max"] * (1 + 1e-9)):
        return f"with l = {l:g} the guaranteed |e| at the deadline exceeds e_max"
    if l > 0 and not (guaranteed(0.999 * l, *args, inp["deadline"]) > inp["e_max"]):
        return f"l = {l:g} is faster than needed: 0.1 % slower still meets e_max"
    return None


CASES = [
    Case(EX, "your requirement: the rate against the root of the funnel's bound", 3,
         lambda: [problem(EX)], close(oracle, rtol=1e-6, atol=1e-12)),
    Case(EX, "your requirement met at the deadline, and by no slower funnel", 1,
         lambda: [problem(EX)], satisfies(slowest)),
]

test_public = pytest_tests(CASES)
