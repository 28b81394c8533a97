"""INSTRUCTOR-ONLY-HIDDEN-TESTS for exercise 08 (tune).

The specification (``plants.TUNING_SPEC``, the settling time in the student's window) on the
student's joint 20 % heavier with a 20 % heavier load, and the student's joint with a second
settling window drawn from the same id (salt ``hidden-1``). Points: 2 + 2.
"""
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "exercises"))
from test_ex08_tuning import FG, meets_spec  # noqa: E402

from admit_course.grading.cases import Case, pytest_tests  # noqa: E402
from admit_course.grading.problems import problem  # noqa: E402

CASES = [
    Case(FG, "your joint 20 % heavier, with a 20 % heavier load: still in your window", 2,
         lambda: [problem(FG)], meets_spec(1.2, 1.2)),
    Case(FG, "your joint with another settling window", 2, lambda: [problem(FG, salt="hidden-1")],
         meets_spec()),
]

test_hidden = pytest_tests(CASES)
