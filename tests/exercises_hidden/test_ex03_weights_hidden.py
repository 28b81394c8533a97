"""INSTRUCTOR-ONLY-HIDDEN-TESTS for exercise 03 (tune).

The student's specification and two more of the same id, simulated as in the public test,
within 0.5 %; bad inputs raise ValueError. Points: 3 + 1.
"""
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "exercises"))
from test_ex03_weights import EX, rises_on_time  # noqa: E402

from admit_course.grading.cases import Case, pytest_tests, raises, satisfies  # noqa: E402
from admit_course.grading.problems import problem  # noqa: E402


def specs():
    return [problem(EX)] + [problem(EX, salt=f"hidden-{i}") for i in (1, 2)]


CASES = [
    Case(EX, "your specification and two more: the 90 % rise on time", 3, specs,
         satisfies(rises_on_time(0.005)), kind="correct"),
    Case(EX, "rise_time <= 0, r <= 0, NaN raise ValueError", 1,
         lambda: [dict(rise_time=0.0, r=1.0), dict(rise_time=0.02, r=-1.0),
                  dict(rise_time=float("nan"), r=1.0)], raises("ValueError")),
]

test_hidden = pytest_tests(CASES)
