"""Public test of exercise 07 (diagnose), ``admit_course/exercises/ex07_diagnose.py``.

On the student's own log: the sample found here by a plain loop over samples and joints (the
first ``e <= lo`` or ``e >= hi``), its time exactly and its joint. Points: 3.
"""
import numpy as np

from admit_course.grading.cases import Case, pytest_tests, satisfies
from admit_course.grading.problems import problem

EX = "ex07_diagnose.first_violation"


def first_by_loop(t, e, lo, hi):
    for k in range(len(t)):
        for j in range(e.shape[1]):
            if not (lo[k, j] < e[k, j] < hi[k, j]):
                return float(t[k]), j
    return float("nan"), -1


def same_sample(inp, out):
    if not (isinstance(out, tuple) and len(out) == 2):
        return f"expected (time, joint), got {out!r}"[:200]
    tt, jj = float(np.asarray(out[0], dtype=float)), float(np.asarray(out[1], dtype=float))
    t_ref, j_ref = first_by_loop(inp["t"], inp["e"], inp["lo"], inp["hi"])
    if not (tt == t_ref and jj == j_ref):
        return f"the log first leaves its funnel at t = {t_ref:.3f} s on joint {j_ref}, got ({tt}, {jj})"
    return None


CASES = [
    Case(EX, "your log: the first sample outside the funnel, and its joint", 3,
         lambda: [problem(EX)], satisfies(same_sample), kind="correct"),
]

test_public = pytest_tests(CASES)
