"""Public tests of exercise 04 (design), ``admit_course/exercises/ex04_admittance_design.py``.

Tolerances: ``(M_d, D_d)`` within 2e-3 relative of the design computed here independently (the
step response of ``1/(s² + 2ζs + 1)`` through its complex poles, the last exit from the 5 % band
located on a dense grid and refined with brentq); simulated exactly (matrix exponential, 1 ms,
``admit_course.grading.plants.admittance_step_response``), the bend settles within 1 % (plus one
sample) of the requested time (the stiffnesses, times and ζ drawn from the student id), to ``τ/K_d`` within 0.1 %, and overshoots as ζ dictates
(``100 exp(−ζπ/√(1−ζ²))`` %, within 0.5 points). Points: 2 + 1 + 1.
"""
import functools
import math

import numpy as np
from scipy.optimize import brentq

from admit_course.grading import plants
from admit_course.grading.cases import Case, close, pytest_tests, satisfies
from admit_course.grading.students import student_rng


def unit_step(x, zeta):
    """``1 − Re((r2 e^{r1 x} − r1 e^{r2 x})/(r2 − r1))``: the poles r1, r2 of s² + 2ζs + 1."""
    x = np.asarray(x, dtype=float)
    if abs(zeta - 1.0) < 1e-12:
        return 1.0 - np.exp(-x) * (1.0 + x)
    r1, r2 = np.roots([1.0, 2.0 * zeta, 1.0]).astype(complex)
    return 1.0 - ((r2 * np.exp(r1 * x) - r1 * np.exp(r2 * x)) / (r2 - r1)).real


@functools.lru_cache(maxsize=64)
def settling_constant(zeta):
    xs = np.linspace(0.0, 60.0 * max(zeta, 1 / zeta), 120001)
    k = np.nonzero(np.abs(unit_step(xs, zeta) - 1.0) > 0.05)[0][-1]
    return brentq(lambda x: abs(float(unit_step(x, zeta)) - 1.0) - 0.05, xs[k], xs[k + 1], xtol=1e-13)


def oracle(K_d, settling_time, zeta=1.0):
    wn = settling_constant(zeta) / settling_time
    M = K_d / wn**2
    return M, 2.0 * zeta * math.sqrt(K_d * M)


def simulated(inp, out):
    M, D = (float(v) for v in np.asarray(out, dtype=float).ravel()[:2])
    K, ts, z = inp["K_d"], inp["settling_time"], inp.get("zeta", 1.0)
    if not (M > 0 and D > 0):
        return f"M_d = {M}, D_d = {D} must be > 0"
    dt = min(1e-3, ts / 400)
    t, e = plants.admittance_step_response(M, D, K, tau=1.0, T=4 * ts, dt=dt)
    final = 1.0 / K
    if not (abs(e[-1] - final) <= 1e-3 * final):
        return f"the bend ends at {e[-1]:.5g} rad, expected tau/K_d = {final:.5g}"
    got = plants.settling_time(t, e - final, final)
    if not (abs(got - ts) <= 0.01 * ts + dt):
        return f"settles at {got:.4g} s, expected {ts:g} s"
    os_expected = 100 * math.exp(-z * math.pi / math.sqrt(1 - z * z)) if z < 1 else 0.0
    os_got = 100 * max(0.0, (e.max() - final) / final)
    if not (abs(os_got - os_expected) <= 0.5):
        return f"overshoot {os_got:.2f} %, expected {os_expected:.2f} % for zeta = {z}"
    return None


def critical():
    """The student's two critically damped specifications."""
    rng = student_rng("ex04_admittance_design.design_admittance", "critical")
    return [dict(K_d=round(float(rng.uniform(8, 80)), 1), settling_time=round(float(rng.uniform(0.3, 1.5)), 2)),
            dict(K_d=round(float(rng.uniform(8, 80)), 1), settling_time=round(float(rng.uniform(0.3, 1.5)), 2),
                 zeta=1.0)]


def underdamped():
    """The student's underdamped specification (ζ in [0.65, 0.9])."""
    rng = student_rng("ex04_admittance_design.design_admittance", "underdamped")
    return [dict(K_d=round(float(rng.uniform(8, 80)), 1), settling_time=round(float(rng.uniform(0.3, 1.5)), 2),
                 zeta=round(float(rng.uniform(0.65, 0.9)), 3))]


DA = "ex04_admittance_design.design_admittance"
CASES = [
    Case(DA, "critically damped designs against the independent computation", 2, critical,
         close(oracle, rtol=2e-3, atol=0.0)),
    Case(DA, "zeta = 0.8 against the independent computation", 1, underdamped,
         close(oracle, rtol=2e-3, atol=0.0)),
    Case(DA, "zeta = 0.8 simulated: settles at t_s, overshoots as zeta says", 1, underdamped,
         satisfies(simulated)),
]

test_public = pytest_tests(CASES)
