"""Public tests of exercise 07 (``admit_course/exercises/ex07_controller.py``).

Tolerances: within 1e-12 + 1e-10 relative of the sympy-lambdified eq. (31); with ``q̇ = v^d``
the normalised error must obey ``d(e/ρ)/dt = −k1 η`` to 1e-9. Points: 2 + 2.
"""
import numpy as np
import sympy as sp

from admit_course.grading.cases import Case, close, pytest_tests, satisfies

_e, _eta, _rho, _rhod, _qdd, _k1 = sp.symbols("e eta rho rhod qdd k1")
VD = sp.lambdify((_e, _eta, _rho, _rhod, _qdd, _k1),
                 -_k1 * _rho * _eta + _qdd + _rhod / _rho * _e, "numpy")


def oracle(e_q, eta, rho, rho_dot, qd_d, k1):
    return np.asarray(VD(e_q, eta, rho, rho_dot, qd_d, k1), dtype=float) * np.ones_like(e_q)


def paper_gains(seed=707, count=8):
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(count):
        rho = float(rng.uniform(0.03, 0.2))
        out.append(dict(e_q=rng.uniform(-0.5, 0.5, 2) * rho, eta=rng.normal(size=2), rho=rho,
                        rho_dot=float(-rng.uniform(0, 0.3)), qd_d=rng.normal(size=2),
                        k1=np.array([12.0, 1.0])))
    return out


def decays(inp, out):
    vd = np.asarray(out, dtype=float)
    e, rho, rhod = inp["e_q"], inp["rho"], inp["rho_dot"]
    edot = vd - inp["qd_d"]                       # q̇ = v^d
    xdot = (edot * rho - e * rhod) / rho**2       # d(e/rho)/dt
    err = np.max(np.abs(xdot + inp["k1"] * inp["eta"]))
    return None if err <= 1e-9 * (1 + np.max(np.abs(xdot))) else \
        f"d(e/rho)/dt = {xdot} but -k1 eta = {-inp['k1'] * inp['eta']}"


DV = "ex07_controller.desired_velocity"
CASES = [
    Case(DV, "paper's k1 = [12, 1] against sympy", 2, paper_gains, close(oracle, rtol=1e-10)),
    Case(DV, "with qd = v^d the normalised error obeys d(e/rho)/dt = -k1 eta", 2, paper_gains,
         satisfies(decays)),
]

test_public = pytest_tests(CASES)
