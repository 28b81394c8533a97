"""INSTRUCTOR-ONLY-HIDDEN-TESTS for exercise 01 (predict).

The student's arm and two more drawn from the same id, against 200 000 noisy skeletons (within
3 %); bad inputs raise ValueError. Points: 3 + 1.
"""
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "exercises"))
from test_ex01_noise import EX, matches_monte_carlo  # noqa: E402

from admit_course.grading.cases import Case, pytest_tests, raises, satisfies  # noqa: E402
from admit_course.grading.problems import problem  # noqa: E402


def arms():
    return [problem(EX)] + [problem(EX, salt=f"hidden-{i}") for i in (1, 2)]


def bad():
    return [dict(length_a=0.0, length_b=0.3, angle=1.0, sigma=0.004),
            dict(length_a=0.3, length_b=0.3, angle=0.0, sigma=0.004),
            dict(length_a=0.3, length_b=0.3, angle=1.0, sigma=-0.004),
            dict(length_a=float("nan"), length_b=0.3, angle=1.0, sigma=0.004)]


CASES = [
    Case(EX, "your arm and two more: against 200 000 noisy skeletons", 3, arms,
         satisfies(matches_monte_carlo(200000, 0.03)), kind="correct"),
    Case(EX, "zero length, angle 0, sigma < 0, NaN raise ValueError", 1, bad, raises("ValueError")),
]

test_hidden = pytest_tests(CASES)
