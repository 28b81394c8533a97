"""INSTRUCTOR-ONLY-HIDDEN-TESTS for exercise 04 (design).

Tolerances as the public tests, on other stiffnesses, settling times and damping ratios
(0.6, 1.0, 1.3, 2.0: away from the ratios where the 5 % settling time jumps). Points: 2 + 2 + 1.
"""
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "exercises"))
from test_ex04_admittance_design import oracle, simulated  # noqa: E402

from admit_course.grading.cases import Case, close, pytest_tests, raises, satisfies  # noqa: E402
from admit_course.grading.students import student_rng  # noqa: E402


def designs():
    rng = student_rng(DA, "hidden")
    return [dict(K_d=float(rng.uniform(5, 200)), settling_time=float(rng.uniform(0.2, 2.0)),
                 zeta=z) for z in (0.6, 1.0, 1.3, 2.0)]


def bad():
    return [dict(K_d=0.0, settling_time=0.5), dict(K_d=10.0, settling_time=-1.0),
            dict(K_d=10.0, settling_time=0.5, zeta=0.1), dict(K_d=10.0, settling_time=0.5, zeta=5.0),
            dict(K_d=float("nan"), settling_time=0.5)]


DA = "ex04_admittance_design.design_admittance"
CASES = [
    Case(DA, "other stiffnesses, settling times, damping ratios", 2, designs,
         close(oracle, rtol=2e-3, atol=0.0)),
    Case(DA, "simulated: settle at t_s with the overshoot of zeta", 2, designs, satisfies(simulated)),
    Case(DA, "K_d <= 0, t_s <= 0, zeta outside [0.3, 3], NaN raise ValueError", 1, bad,
         raises("ValueError")),
]

test_hidden = pytest_tests(CASES)
