"""INSTRUCTOR-ONLY-HIDDEN-TESTS for exercise 06 (design).

The student's requirement and two more of the same id, plus one the funnel meets without
decaying (answer 0); an unreachable requirement and bad inputs raise ValueError. Points: 2 + 1 + 1.
"""
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "exercises"))
from test_ex06_funnel import EX, oracle, slowest  # noqa: E402

from admit_course.grading.cases import Case, close, pytest_tests, raises, satisfies  # noqa: E402
from admit_course.grading.problems import problem  # noqa: E402


def reqs():
    return ([problem(EX)] + [problem(EX, salt=f"hidden-{i}") for i in (1, 2)]
            + [dict(rho0=0.1, rho_inf=0.01, sigma=0.5, e_max=0.2, deadline=1.0)])


CASES = [
    Case(EX, "your requirement, two more, one met without decay", 2, reqs,
         close(oracle, rtol=1e-6, atol=1e-12)),
    Case(EX, "met at the deadline by no slower funnel", 1, reqs, satisfies(slowest)),
    Case(EX, "unreachable e_max, rho_inf >= rho0, sigma <= 0, NaN raise ValueError", 1,
         lambda: [dict(rho0=0.2, rho_inf=0.01, sigma=5.0, e_max=0.04, deadline=1.0),
                  dict(rho0=0.01, rho_inf=0.02, sigma=1.0, e_max=0.1, deadline=1.0),
                  dict(rho0=0.2, rho_inf=0.01, sigma=0.0, e_max=0.1, deadline=1.0),
                  dict(rho0=0.2, rho_inf=0.01, sigma=1.0, e_max=float("nan"), deadline=1.0)],
         raises("ValueError")),
]

test_hidden = pytest_tests(CASES)
