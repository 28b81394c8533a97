"""Public test of exercise 04 (predict), ``admit_course/exercises/ex04_push.py``.

On the student's own admittance and push: the largest ``|e|`` of a simulation by scipy's DOP853
(tolerances 1e-11, the push and the release integrated separately, dense output sampled every
0.1 ms over twelve time constants or periods), within 0.5 %. Points: 4.
"""
import math

import numpy as np
from scipy.integrate import solve_ivp

from admit_course.grading.cases import Case, close, pytest_tests
from admit_course.grading.problems import problem

EX = "ex04_push.peak_bend"


def simulated_peak(M_d, D_d, K_d, tau, duration):
    def f(force):
        return lambda t, x: [x[1], (force - D_d * x[1] - K_d * x[0]) / M_d]
    horizon = 12.0 * max(M_d / D_d, 2 * math.pi / math.sqrt(K_d / M_d))
    a = solve_ivp(f(tau), (0, duration), [0.0, 0.0], method="DOP853", rtol=1e-11, atol=1e-13,
                  dense_output=True)
    b = solve_ivp(f(0.0), (duration, duration + horizon), a.y[:, -1], method="DOP853",
                  rtol=1e-11, atol=1e-13, dense_output=True)
    ta = np.linspace(0, duration, max(int(duration / 1e-4), 2))
    tb = np.linspace(duration, duration + horizon, max(int(horizon / 1e-4), 2))
    return float(max(np.abs(a.sol(ta)[0]).max(), np.abs(b.sol(tb)[0]).max()))


CASES = [
    Case(EX, "your push: the predicted peak against a simulation", 4,
         lambda: [problem(EX)], close(simulated_peak, rtol=5e-3, atol=0.0)),
]

test_public = pytest_tests(CASES)
