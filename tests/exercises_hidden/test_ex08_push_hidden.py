"""INSTRUCTOR-ONLY-HIDDEN-TESTS for exercise 08 (predict).

The student's loop and two more of the same id, plus a start on the other side and a push
towards the far bound; simulated as in the public test.
Points: 3 + 1.
"""
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "exercises"))
from test_ex08_push import EX, settles_there  # noqa: E402

from admit_course.grading.cases import Case, pytest_tests, raises, satisfies  # noqa: E402
from admit_course.grading.problems import problem  # noqa: E402


def loops():
    return ([problem(EX)] + [problem(EX, salt=f"hidden-{i}") for i in (1, 2)]
            + [dict(rho_inf=0.005, k1=4.0, k2=20.0, load=1.0, sigma=5.0, e0=-0.2),
               dict(rho_inf=0.01, k1=6.0, k2=25.0, load=-2.5, sigma=5.0, e0=0.2)])


CASES = [
    Case(EX, "your loop, two more, the other side, a push to the far side", 3, loops,
         satisfies(settles_there), kind="correct"),
    Case(EX, "rho_inf, k1, k2, sigma <= 0, e0 = 0, NaN raise ValueError", 1,
         lambda: [dict(rho_inf=0.0, k1=1.0, k2=1.0, load=1.0, sigma=5.0, e0=0.2),
                  dict(rho_inf=0.01, k1=1.0, k2=1.0, load=1.0, sigma=5.0, e0=0.0),
                  dict(rho_inf=0.01, k1=1.0, k2=float("nan"), load=1.0, sigma=5.0, e0=0.2)],
         raises("ValueError")),
]

test_hidden = pytest_tests(CASES)
