import numpy as np
from scipy.linalg import solve_continuous_are


def riccati_gain(a_tau, q_tau, r):
    if not (np.isfinite(a_tau) and a_tau <= 0):
        raise ValueError("a_tau")
    if not (q_tau > 0 and r > 0):
        raise ValueError("q_tau and r must be positive")
    A = np.array([[0.0, -1.0], [0.0, a_tau]])
    C = np.array([[1.0, 0.0]])
    P = solve_continuous_are(A.T, C.T, np.diag([0.0, q_tau]), np.array([[r]]))
    return P[:, 0] / r, P
