"""Public tests of exercise 03 (derive), ``admit_course/exercises/ex03_riccati_symbolic.py``.

The student's handle (``lever_cm``, ``direction``) is drawn from the student id
(``problems.problem("ex03_riccati_symbolic.closed_form_gain")``). The expressions are evaluated
(30 digits, by ``admit_course.grading.symbolic.evaluate``) at points ``(a, q, r)`` and compared
with scipy's ARE solution for that handle: within 1e-8 relative to the largest entry of ``L``.
At ``a = -1e-12`` they must give ``[sqrt(2 l) w, direction w^2]``, ``w = (q/r)^(1/4)``, within
1e-6 relative. Points: 3 + 1.
"""
import numpy as np
import scipy.linalg

from admit_course.grading.cases import Case, pytest_tests, satisfies
from admit_course.grading.codec import SympyTree
from admit_course.grading.problems import problem
from admit_course.grading.symbolic import evaluate

SYMBOLS = {"a": {"negative": True}, "q": {"positive": True}, "r": {"positive": True}}
POINTS = [dict(a=-0.5, q=1e4, r=1e-3), dict(a=-5.0, q=1e3, r=1e-3), dict(a=-2.0, q=1e8, r=1.0),
          dict(a=-0.01, q=10.0, r=0.1), dict(a=-30.0, q=1e6, r=1e-4), dict(a=-1.0, q=1.0, r=1.0)]


def scipy_gain(a, q, r, lever_cm, direction):
    A = np.array([[0.0, direction * lever_cm / 100.0], [0.0, a]])
    C = np.array([[1.0, 0.0]])
    P = scipy.linalg.solve_continuous_are(A.T, C.T, np.diag([0.0, q]), np.array([[r]]))
    return (P @ C.T / r).ravel()


def values(out, points):
    """The two expressions at ``points`` as an (m, 2) float array, or an error text."""
    if not (isinstance(out, tuple) and len(out) == 2 and all(isinstance(x, SympyTree) for x in out)):
        return f"expected two sympy expressions (L1, L2), got {str(out)[:120]}"
    cols = []
    for expr in out:
        ok, msg, vals = evaluate(expr.tree, SYMBOLS, points)
        if not ok:
            return msg
        if not all(abs(v.imag) <= 1e-12 * (1 + abs(v.real)) for v in vals):
            return "the expression is complex at a test point"
        cols.append([v.real for v in vals])
    return np.array(cols).T


def matches(points, expected):
    def prop(inp, out):
        got = values(out, points)
        if isinstance(got, str):
            return got
        for k, pt in enumerate(points):
            ref = expected(**pt, lever_cm=inp["lever_cm"], direction=inp["direction"])
            err = np.max(np.abs(got[k] - ref)) / np.max(np.abs(ref))
            if not (err <= 1e-8):
                return f"at {pt}: L = {got[k]}, expected {ref} (relative error {err:.2g})"
        return None
    return prop


def random_walk_limit(a, q, r, lever_cm, direction):
    w = (q / r) ** 0.25
    return np.array([np.sqrt(2 * lever_cm / 100.0) * w, direction * w * w])


def near_zero(inp, out):
    pts = [dict(a=-1e-12, q=1e4, r=1e-3), dict(a=-1e-12, q=1e8, r=1.0)]
    got = values(out, pts)
    if isinstance(got, str):
        return got
    for k, pt in enumerate(pts):
        ref = random_walk_limit(**pt, lever_cm=inp["lever_cm"], direction=inp["direction"])
        if not (np.max(np.abs(got[k] - ref) / np.abs(ref)) <= 1e-6):
            return f"at {pt}: L = {got[k]}, expected about {ref}"
    return None


CG = "ex03_riccati_symbolic.closed_form_gain"
CASES = [
    Case(CG, "your handle: L1, L2 equal scipy's ARE gain at six points", 3, lambda: [problem(CG)],
         satisfies(matches(POINTS, scipy_gain), allow_nonfinite=True), kind="correct"),
    Case(CG, "a -> 0: the random-walk gain [sqrt(2 l) w, direction w^2]", 1, lambda: [problem(CG)],
         satisfies(near_zero, allow_nonfinite=True)),
]

test_public = pytest_tests(CASES)
