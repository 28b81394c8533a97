"""Public tests of exercise 03 (``admit_course/exercises/ex03_observer.py``).

Tolerance: ``L`` and ``P`` within 1e-7 of scipy's / python-control's, relative to the largest
entry of each (the entries span orders of magnitude). Points: 3 + 2.
"""
import control
import numpy as np
import scipy.linalg

from admit_course.grading.cases import Case, close, pytest_tests


def scipy_oracle(a_tau, q_tau, r):
    A = np.array([[0.0, -1.0], [0.0, a_tau]])
    C = np.array([[1.0, 0.0]])
    # filter ARE (eq. 16) = control ARE of the dual pair (A^T, C^T)
    P = scipy.linalg.solve_continuous_are(A.T, C.T, np.diag([0.0, q_tau]), np.array([[r]]))
    return (P @ C.T / r).ravel(), P


def control_oracle(a_tau, q_tau, r):
    A = np.array([[0.0, -1.0], [0.0, a_tau]])
    C = np.array([[1.0, 0.0]])
    L, P, _ = control.lqe(A, np.eye(2), C, np.diag([0.0, q_tau]), np.array([[r]]))
    return np.asarray(L).ravel(), np.asarray(P)


def random_walk():
    return [dict(a_tau=0.0, q_tau=q, r=r) for q in (1.0, 1e2, 1e4) for r in (1e-4, 1e-2)]


def stable():
    return [dict(a_tau=a, q_tau=q, r=1e-3) for a in (-0.5, -5.0) for q in (10.0, 1e3)]


RG = "ex03_observer.riccati_gain"
CASES = [
    Case(RG, "random walk A_tau = 0 against scipy", 3, random_walk,
         close(scipy_oracle, rtol=1e-7, rel_to_max=True)),
    Case(RG, "stable A_tau < 0 against python-control lqe", 2, stable,
         close(control_oracle, rtol=1e-7, rel_to_max=True)),
]

test_public = pytest_tests(CASES)
