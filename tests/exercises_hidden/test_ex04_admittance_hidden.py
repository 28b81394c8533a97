"""INSTRUCTOR-ONLY-HIDDEN-TESTS for exercise 04.

Tolerances: 7-joint random inputs 1e-10 relative to the documented scheme; one step at
dt = 1e-5 within 1e-8 (absolute, the local error is O(dt²)) of the exact solution by the
matrix exponential (scipy.linalg.expm). Points: 2 + 1 + 2.
"""
import sys
from pathlib import Path

import numpy as np
import scipy.linalg

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "exercises"))
from test_ex04_admittance import scheme  # noqa: E402

from admit_course.grading.cases import Case, close, pytest_tests, raises  # noqa: E402


def seven(seed=1401, count=6):
    rng = np.random.default_rng(seed)
    return [dict(e=rng.normal(size=7) * 0.1, ed=rng.normal(size=7), tau_h=rng.normal(size=7) * 5,
                 M_d=rng.uniform(0.1, 2, 7), D_d=rng.uniform(0, 30, 7), K_d=rng.uniform(1, 200, 7),
                 dt=float(rng.uniform(1e-4, 5e-3))) for _ in range(count)]


def small_dt():
    rng = np.random.default_rng(1402)
    return [dict(e=rng.normal(size=2) * 0.1, ed=rng.normal(size=2) * 0.1,
                 tau_h=rng.normal(size=2), M_d=np.array([1.0, 2.0]), D_d=np.array([10.0, 3.0]),
                 K_d=np.array([50.0, 20.0]), dt=1e-5) for _ in range(4)]


def exact(e, ed, tau_h, M_d, D_d, K_d, dt):
    e_n, ed_n = [], []
    for i in range(len(e)):
        A = np.array([[0.0, 1.0, 0.0], [-K_d[i] / M_d[i], -D_d[i] / M_d[i], tau_h[i] / M_d[i]],
                      [0.0, 0.0, 0.0]])
        x = scipy.linalg.expm(A * dt) @ np.array([e[i], ed[i], 1.0])
        e_n.append(x[0])
        ed_n.append(x[1])
    return np.array(e_n), np.array(ed_n)


def bad():
    ok = dict(e=np.zeros(2), ed=np.zeros(2), tau_h=np.ones(2), M_d=np.ones(2), D_d=np.ones(2),
              K_d=np.ones(2), dt=1e-3)
    return [dict(ok, M_d=np.array([1.0, 0.0])), dict(ok, K_d=np.array([-1.0, 1.0])),
            dict(ok, D_d=np.array([-1.0, 1.0])), dict(ok, dt=0.0), dict(ok, e=np.zeros(3)),
            dict(ok, tau_h=np.array([np.inf, 0.0]))]


AS = "ex04_admittance.admittance_step"
CASES = [
    Case(AS, "7 joints, random parameters", 2, seven, close(scheme, rtol=1e-10)),
    Case(AS, "small step agrees with the exact solution", 1, small_dt,
         close(exact, rtol=0.0, atol=1e-8)),
    Case(AS, "M_d, K_d <= 0, D_d < 0, dt <= 0, shapes, inf raise ValueError", 2, bad,
         raises("ValueError")),
]

test_hidden = pytest_tests(CASES)
