"""Public tests of exercise 02 (``admit_course/exercises/ex02_momentum.py``).

Tolerance: within 1e-12 + 1e-10·|u| of an explicit-loop evaluation of eq. (12)
``u_i = τ_i + Σ_j C_ji q̇_j − G_i``. Points: 2 + 2.
"""
import numpy as np

from admit_course.grading.cases import Case, close, pytest_tests


def loop_oracle(tau, C, qd, G):
    n = len(tau)
    return np.array([tau[i] + sum(C[j, i] * qd[j] for j in range(n)) - G[i] for i in range(n)])


def small():
    return [dict(tau=np.array([1.0, -2.0]), C=np.array([[0.5, -1.0], [2.0, 0.0]]),
                 qd=np.array([0.3, -0.7]), G=np.array([4.0, 1.5]))]


def random_inputs(seed=303, n=7, count=10):
    rng = np.random.default_rng(seed)
    return [dict(tau=rng.normal(size=n) * 10, C=rng.normal(size=(n, n)),
                 qd=rng.normal(size=n), G=rng.normal(size=n) * 20) for _ in range(count)]


MI = "ex02_momentum.momentum_input"
CASES = [
    Case(MI, "2 joints, asymmetric C (the transpose matters)", 2, small,
         close(loop_oracle, rtol=1e-10)),
    Case(MI, "7 joints, random", 2, random_inputs, close(loop_oracle, rtol=1e-10)),
]

test_public = pytest_tests(CASES)
