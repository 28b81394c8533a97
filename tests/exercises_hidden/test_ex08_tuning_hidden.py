"""INSTRUCTOR-ONLY-HIDDEN-TESTS for exercise 08 (tune).

The same specification (``plants.TUNING_SPEC``) on the student's joint 20 % heavier with a 20 %
heavier load, and on the student's joint started from the other side. Points: 2 + 2.
"""
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "exercises"))
from test_ex08_tuning import FG, meets_spec  # noqa: E402

from admit_course.grading.cases import Case, pytest_tests  # noqa: E402
from admit_course.grading.problems import problem  # noqa: E402

CASES = [
    Case(FG, "your joint 20 % heavier, with a 20 % heavier load", 2, lambda: [problem(FG)],
         meets_spec(1.2, 1.2)),
    Case(FG, "your joint started on the other side", 2, lambda: [problem(FG)],
         meets_spec(side=-1.0)),
]

test_hidden = pytest_tests(CASES)
