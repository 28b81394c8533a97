"""INSTRUCTOR-ONLY-HIDDEN-TESTS for exercise 08 (tune).

The same specification (``plants.TUNING_SPEC``) on two other plants: a heavier joint with a
heavier load (J 0.5 kg m², d 0.75 N m), and a start on the other side (e(0) = -0.15 rad,
d 0.7 N m). Points: 2 + 2.
"""
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "exercises"))
from test_ex08_tuning import meets_spec  # noqa: E402

from admit_course.grading import plants  # noqa: E402
from admit_course.grading.cases import Case, pytest_tests  # noqa: E402

FG = "ex08_tuning.funnel_gains"
CASES = [
    Case(FG, "the specification on a heavier joint with a heavier load", 2, lambda: [{}],
         meets_spec(plants.with_plant(J=0.5, d=0.75))),
    Case(FG, "the specification starting on the other side", 2, lambda: [{}],
         meets_spec(plants.with_plant(e0=-0.15, d=0.7))),
]

test_hidden = pytest_tests(CASES)
