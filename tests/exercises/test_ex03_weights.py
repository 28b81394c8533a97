"""Public test of exercise 03 (tune), ``admit_course/exercises/ex03_weights.py``.

On the student's own specification: the gain from scipy's continuous Riccati solver
(``solve_continuous_are`` on the dual pair, ``L = P Cᵀ/R``), the step of the external torque
simulated exactly (matrix exponential on a grid of ``rise_time/4000``, the crossing of 90 %
interpolated linearly); the first crossing within 1 % of ``rise_time``. Points: 4.
"""
import numpy as np
import scipy.linalg

from admit_course.grading.cases import Case, pytest_tests, satisfies
from admit_course.grading.problems import problem

EX = "ex03_weights.riccati_weights"


def rise_90(Q_tau, r, horizon):
    A = np.array([[0.0, -1.0], [0.0, 0.0]])
    C = np.array([[1.0, 0.0]])
    P = scipy.linalg.solve_continuous_are(A.T, C.T, np.diag([0.0, Q_tau]), np.array([[r]]))
    L1, L2 = (P @ C.T / r).ravel()
    # states (p, p̂, τ̂) with τ_ext = 1 from t = 0: ṗ = −1, p̂' = −τ̂ + L1 (p − p̂), τ̂' = L2 (p − p̂)
    F = np.array([[0, 0, 0, -1.0], [L1, -L1, -1.0, 0], [L2, -L2, 0, 0], [0, 0, 0, 0]])
    n = 4000
    h = horizon / n
    Phi = scipy.linalg.expm(F * h)
    x = np.array([0.0, 0.0, 0.0, 1.0])
    prev = 0.0
    for k in range(1, n + 1):
        x = Phi @ x
        if x[2] >= 0.9:
            return (k - 1 + (0.9 - prev) / (x[2] - prev)) * h
        prev = x[2]
    return np.inf


def rises_on_time(rtol):
    def prop(inp, out):
        Q = float(np.asarray(out, dtype=float).ravel()[0])
        if not (Q > 0):
            return f"Q_tau = {Q:g} must be > 0"
        got = rise_90(Q, inp["r"], 4 * inp["rise_time"])
        if not (abs(got - inp["rise_time"]) <= rtol * inp["rise_time"]):
            return f"the estimate reaches 90 % at {got * 1e3:.3f} ms, required {inp['rise_time'] * 1e3:.3f} ms"
        return None
    return prop


CASES = [
    Case(EX, "your specification: the simulated estimate reaches 90 % at the rise time", 5,
         lambda: [problem(EX)], satisfies(rises_on_time(0.01)), kind="correct"),
]

test_public = pytest_tests(CASES)
