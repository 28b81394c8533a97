"""INSTRUCTOR-ONLY-HIDDEN-TESTS for exercise 04 (predict).

The student's push and two more of the same id, plus a push long enough to settle and a light,
barely damped arm whose peak comes after the release; against the simulation within 0.5 %.
Points: 3 + 1.
"""
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "exercises"))
from test_ex04_push import EX, simulated_peak  # noqa: E402

from admit_course.grading.cases import Case, close, pytest_tests, raises  # noqa: E402
from admit_course.grading.problems import problem  # noqa: E402


def pushes():
    return ([problem(EX)] + [problem(EX, salt=f"hidden-{i}") for i in (1, 2)]
            + [dict(M_d=0.5, D_d=4.0, K_d=20.0, tau=-3.0, duration=5.0),
               dict(M_d=0.3, D_d=0.4, K_d=30.0, tau=5.0, duration=0.02)])


CASES = [
    Case(EX, "your push, two more, a long one and a short one on a light arm", 3, pushes,
         close(simulated_peak, rtol=5e-3, atol=0.0)),
    Case(EX, "M_d, D_d, K_d or duration <= 0, NaN raise ValueError", 1,
         lambda: [dict(M_d=0.0, D_d=1.0, K_d=1.0, tau=1.0, duration=0.1),
                  dict(M_d=1.0, D_d=1.0, K_d=1.0, tau=1.0, duration=0.0),
                  dict(M_d=1.0, D_d=float("nan"), K_d=1.0, tau=1.0, duration=0.1)],
         raises("ValueError")),
]

test_hidden = pytest_tests(CASES)
