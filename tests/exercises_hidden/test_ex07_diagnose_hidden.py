"""INSTRUCTOR-ONLY-HIDDEN-TESTS for exercise 07 (diagnose).

The student's log and two more of the same id; a log that never leaves (``(nan, -1)``); one
leaving exactly on a bound; bad shapes raise ValueError. Points: 2 + 1 + 1.
"""
import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "exercises"))
from test_ex07_diagnose import EX, same_sample  # noqa: E402

from admit_course.grading.cases import Case, pytest_tests, raises, satisfies  # noqa: E402
from admit_course.grading.problems import problem  # noqa: E402


def logs():
    return [problem(EX)] + [problem(EX, salt=f"hidden-{i}") for i in (1, 2)]


def edge_logs():
    t = np.arange(5) * 0.1
    lo, hi = -np.ones((5, 2)), np.ones((5, 2))
    inside = np.zeros((5, 2))
    touch = inside.copy()
    touch[3, 1] = 1.0
    return [dict(t=t, e=inside, lo=lo, hi=hi, _expect=(math.nan, -1)),
            dict(t=t, e=touch, lo=lo, hi=hi, _expect=(0.30000000000000004, 1))]


def edge(inp, out):
    if not (isinstance(out, tuple) and len(out) == 2):
        return f"expected (time, joint), got {out!r}"[:200]
    tt, jj = (float(np.asarray(v, dtype=float)) for v in out)
    te, je = inp["_expect"]
    ok = (math.isnan(te) and math.isnan(tt) or tt == te) and jj == je
    return None if ok else f"expected {inp['_expect']}, got ({tt}, {jj})"


CASES = [
    Case(EX, "your log and two more: the first sample outside, its joint", 2, logs,
         satisfies(same_sample), kind="correct"),
    Case(EX, "a log that stays inside, one that touches a bound", 1, edge_logs,
         satisfies(edge, allow_nonfinite=True), kind="correct"),
    Case(EX, "shapes differ, NaN raise ValueError", 1,
         lambda: [dict(t=np.arange(3.0), e=np.zeros((4, 2)), lo=-np.ones((4, 2)), hi=np.ones((4, 2))),
                  dict(t=np.arange(3.0), e=np.full((3, 1), np.nan), lo=-np.ones((3, 1)), hi=np.ones((3, 1)))],
         raises("ValueError")),
]

test_hidden = pytest_tests(CASES)
