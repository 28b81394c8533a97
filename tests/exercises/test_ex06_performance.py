"""Public tests of exercise 06 (``admit_course/exercises/ex06_performance.py``).

Tolerances: ``performance_bound`` within 1e-12 + 1e-10 relative of the sympy-lambdified
eq. (26); ``transformed_error`` recovers η from ``e = ρ R(η)`` (eq. 27b corrected, the inverse
of P, errata E5.1) within 1e-9, and gives η = 0 at zero error. Points: 2 + 1 and 2 + 1.
"""
import numpy as np
import sympy as sp

from admit_course.grading.cases import Case, assert_close, close, pytest_tests

_t, _r0, _ri, _p = sp.symbols("t rho0 rho_inf p", positive=True)
RHO = sp.lambdify((_t, _r0, _ri, _p), (_r0 - _ri) * sp.exp(-_p * _t) + _ri, "numpy")


def rho_oracle(t, rho0, rho_inf, p):
    return np.asarray(RHO(np.asarray(t, dtype=float), rho0, rho_inf, p), dtype=float)


def paper_values():
    return [dict(t=np.linspace(0.0, 20.0, 41), rho0=0.2, rho_inf=0.03, p=p) for p in (0.5, 2.0)]


def scalar_t():
    return [dict(t=0.0, rho0=0.2, rho_inf=0.03, p=1.0), dict(t=1e3, rho0=0.2, rho_inf=0.03, p=1.0)]


def R(eta, sigma, positive):
    # eq. (27b) corrected (errata E5.1): R+(eta) = sigma (e^eta - 1) / (1 + sigma e^eta),
    # R-(eta) = -R+(-eta)
    s = 1.0 if positive else -1.0
    ex = np.exp(s * eta)
    return s * sigma * (ex - 1) / (1 + sigma * ex)


def round_trip(seed=606):
    rng = np.random.default_rng(seed)
    out = []
    for positive in (True, False):
        eta = rng.uniform(-4, 4, size=12)
        rho = rng.uniform(0.03, 0.2, size=12)
        out.append(dict(e=rho * R(eta, 5.0, positive), rho=rho, sigma=5.0, positive=positive,
                        _eta=eta))
    return out


def strip(inputs):
    return lambda: [{k: v for k, v in d.items() if not k.startswith("_")} for d in inputs()]


def eta_known(inputs, outputs):
    # the eta each e was built from (e = rho R(eta)), regenerated from the same seed
    for k, (full, out) in enumerate(zip(round_trip(), outputs)):
        assert_close(out, full["_eta"], atol=1e-9, rtol=0.0, what=f"call {k}")


def zero_error():
    return [dict(e=np.zeros(3), rho=np.full(3, 0.2), sigma=s, positive=pos)
            for s in (0.5, 5.0) for pos in (True, False)]


PB = "ex06_performance.performance_bound"
TE = "ex06_performance.transformed_error"
CASES = [
    Case(PB, "paper's rho0 = 0.2, rho_inf = 0.03 against sympy", 2, paper_values,
         close(rho_oracle, rtol=1e-10)),
    Case(PB, "scalar t: rho(0) = rho0, rho(1000) = rho_inf", 1, scalar_t,
         close(rho_oracle, rtol=1e-10)),
    Case(TE, "P inverts R (eq. 27b), both branches", 2, strip(round_trip), eta_known),
    Case(TE, "zero error gives eta = 0 (both branches)", 1, zero_error,
         close(lambda e, **kw: np.zeros(e.shape), atol=1e-12), kind="property"),
]

test_public = pytest_tests(CASES)
