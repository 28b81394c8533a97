"""INSTRUCTOR-ONLY-HIDDEN-TESTS for exercise 07. Tolerances as the public tests.
Points: 1 + 1 + 2.
"""
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "exercises"))
from test_ex07_controller import oracle  # noqa: E402

from admit_course.grading.cases import Case, close, pytest_tests, raises  # noqa: E402


def scalar_k1():
    rng = np.random.default_rng(1701)
    return [dict(e_q=rng.normal(size=3) * 0.01, eta=rng.normal(size=3), rho=0.1, rho_dot=-0.05,
                 qd_d=rng.normal(size=3), k1=4.0) for _ in range(4)]


def seven():
    rng = np.random.default_rng(1702)
    return [dict(e_q=rng.normal(size=7) * 0.01, eta=rng.normal(size=7), rho=float(rng.uniform(0.05, 1)),
                 rho_dot=float(-rng.uniform(0, 1)), qd_d=rng.normal(size=7),
                 k1=rng.uniform(0.5, 20, 7)) for _ in range(4)]


def bad():
    ok = dict(e_q=np.zeros(2), eta=np.zeros(2), rho=0.1, rho_dot=-0.1, qd_d=np.zeros(2),
              k1=np.array([12.0, 1.0]))
    return [dict(ok, rho=0.0), dict(ok, k1=np.array([12.0, 0.0])), dict(ok, eta=np.zeros(3)),
            dict(ok, qd_d=np.array([np.nan, 0.0]))]


DV = "ex07_controller.desired_velocity"
CASES = [
    Case(DV, "scalar k1 broadcast over joints", 1, scalar_k1, close(oracle, rtol=1e-10)),
    Case(DV, "7 joints", 1, seven, close(oracle, rtol=1e-10)),
    Case(DV, "rho <= 0, k1 <= 0, shape mismatch, NaN raise ValueError", 2, bad, raises("ValueError")),
]

test_hidden = pytest_tests(CASES)
