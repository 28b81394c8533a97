"""INSTRUCTOR-ONLY-HIDDEN-TESTS for exercise 05 (design).

The student's function and two more of the same id, as in the public test; bad inputs raise
ValueError. Points: 3 + 1.
"""
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "exercises"))
from test_ex05_centres import EX, fewest  # noqa: E402

from admit_course.grading.cases import Case, pytest_tests, raises, satisfies  # noqa: E402
from admit_course.grading.problems import problem  # noqa: E402


def functions():
    return [problem(EX)] + [problem(EX, salt=f"hidden-{i}") for i in (1, 2)]


CASES = [
    Case(EX, "your function and two more: the fewest centres", 3, functions, satisfies(fewest),
         kind="correct"),
    Case(EX, "tolerance <= 0, NaN raise ValueError", 1,
         lambda: [dict(frequency=3.0, curvature=0.0, tolerance=0.0),
                  dict(frequency=float("nan"), curvature=0.0, tolerance=0.01)],
         raises("ValueError")),
]

test_hidden = pytest_tests(CASES)
