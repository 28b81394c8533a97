"""Public test of exercise 05 (design), ``admit_course/exercises/ex05_centres.py``.

On the student's own function and tolerance: the fits of every ``N`` up to the answer are
computed here (scipy's ``lstsq`` on the 401 points): the answer's largest error is within the
tolerance and every smaller ``N``'s is not. Points: 4.
"""
import numpy as np
import scipy.linalg

from admit_course.grading.cases import Case, pytest_tests, satisfies
from admit_course.grading.problems import problem

EX = "ex05_centres.fewest_centres"


def fit_error(n, frequency, curvature):
    x = np.linspace(-1.0, 1.0, 401)
    f = np.sin(frequency * x) + curvature * x**2
    c = np.linspace(-1.0, 1.0, n)
    S = np.exp(-((x[:, None] - c[None, :]) * (n - 1) / 4.0) ** 2)
    W = scipy.linalg.lstsq(S, f)[0]
    return float(np.max(np.abs(S @ W - f)))


def fewest(inp, out):
    a = np.asarray(out, dtype=float).ravel()
    if a.size != 1 or not (a[0] == round(a[0]) and 2 <= a[0] <= 200):
        return f"expected one whole number of centres in [2, 200], got {out!r}"
    n = int(a[0])
    err = fit_error(n, inp["frequency"], inp["curvature"])
    if not (err <= inp["tolerance"]):
        return f"{n} centres fit with largest error {err:.4g} > tolerance {inp['tolerance']:g}"
    for m in range(2, n):
        em = fit_error(m, inp["frequency"], inp["curvature"])
        if em <= inp["tolerance"]:
            return f"{m} centres already reach {em:.4g} <= {inp['tolerance']:g}: {n} is not the fewest"
    return None


CASES = [
    Case(EX, "your function: enough centres, and no fewer would do", 4,
         lambda: [problem(EX)], satisfies(fewest), kind="correct"),
]

test_public = pytest_tests(CASES)
