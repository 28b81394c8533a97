"""INSTRUCTOR-ONLY-HIDDEN-TESTS for exercise 06.

Tolerances as the public tests; ρ strictly decreasing toward ρ∞ for increasing t; errors
outside the funnel raise ValueError (never NaN or inf). Points: 1 + 1 + 2 and 2 + 2 + 1.
"""
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "exercises"))
from test_ex06_performance import R, rho_oracle  # noqa: E402

from admit_course.grading.cases import Case, assert_close, close, pytest_tests, raises, satisfies  # noqa: E402


def decreasing(inp, out):
    r = np.asarray(out, dtype=float)
    ok = np.all(np.diff(r) < 0) and np.all(r > inp["rho_inf"])
    return None if ok else "rho must decrease strictly and stay above rho_inf"


def bad_rho():
    return [dict(t=1.0, rho0=0.03, rho_inf=0.2, p=1.0), dict(t=1.0, rho0=0.2, rho_inf=0.0, p=1.0),
            dict(t=1.0, rho0=0.2, rho_inf=0.03, p=0.0), dict(t=-1.0, rho0=0.2, rho_inf=0.03, p=1.0),
            dict(t=1.0, rho0=0.2, rho_inf=-0.1, p=1.0)]


def other_sigma(seed=1601):
    rng = np.random.default_rng(seed)
    out = []
    for sigma in (0.2, 1.0, 3.0):
        for positive in (True, False):
            eta = rng.uniform(-3, 3, 9)
            rho = rng.uniform(0.01, 0.5, 9)
            out.append(dict(e=rho * R(eta, sigma, positive), rho=rho, sigma=sigma,
                            positive=positive, _eta=eta))
    return out


def eta_known(inputs, outputs):
    for k, (full, out) in enumerate(zip(other_sigma(), outputs)):
        assert_close(out, full["_eta"], atol=1e-8, rtol=0.0, what=f"call {k}")


def outside():
    return [dict(e=np.array([0.25]), rho=np.array([0.2]), sigma=5.0, positive=True),
            dict(e=np.array([0.2]), rho=np.array([0.2]), sigma=5.0, positive=True),
            dict(e=np.array([-1.0]), rho=np.array([0.2]), sigma=5.0, positive=True),
            dict(e=np.array([-0.2]), rho=np.array([0.2]), sigma=5.0, positive=False),
            dict(e=np.array([0.0]), rho=np.array([0.0]), sigma=5.0, positive=True),
            dict(e=np.array([0.0]), rho=np.array([0.2]), sigma=0.0, positive=True)]


def random_funnels(seed=1602):
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(5):
        rho_inf = float(rng.uniform(0.001, 0.1))
        out.append(dict(t=rng.uniform(0, 8, 17), rho0=rho_inf + float(rng.uniform(0.01, 1)),
                        rho_inf=rho_inf, p=float(rng.uniform(0.1, 10))))
    return out


PB = "ex06_performance.performance_bound"
TE = "ex06_performance.transformed_error"
CASES = [
    Case(PB, "random funnels against sympy", 1, random_funnels, close(rho_oracle, rtol=1e-10)),
    Case(PB, "strictly decreasing toward rho_inf", 1,
         lambda: [dict(t=np.linspace(0, 5, 50), rho0=1.0, rho_inf=0.1, p=0.7)], satisfies(decreasing)),
    Case(PB, "rho_inf >= rho0, rho_inf <= 0, p <= 0, t < 0 raise ValueError", 2, bad_rho,
         raises("ValueError")),
    Case(TE, "other sigma: P inverts R", 2,
         lambda: [{k: v for k, v in d.items() if not k.startswith("_")} for d in other_sigma()],
         eta_known),
    Case(TE, "outside the funnel, rho <= 0, sigma <= 0 raise ValueError", 2, outside,
         raises("ValueError")),
    Case(TE, "scalar inputs", 1,
         lambda: [dict(e=0.05, rho=0.2, sigma=5.0, positive=True)],
         close(lambda e, rho, sigma, positive: np.log((e / rho + sigma) / (sigma * (1 - e / rho))),
               atol=1e-12)),
]

test_hidden = pytest_tests(CASES)


from hypothesis import given, settings, strategies as st  # noqa: E402


@settings(max_examples=60, deadline=None)
@given(st.floats(-8, 8), st.floats(0.05, 20), st.floats(1e-3, 1.0), st.booleans())
def test_reference_inverts_R_and_is_zero_at_zero(eta, sigma, rho, positive):
    from admit_course.exercises.ex06_performance import transformed_error

    e = rho * R(np.array([eta]), sigma, positive)
    x = e / rho
    lo, hi = (-sigma, 1.0) if positive else (-1.0, sigma)
    if not (lo < x[0] < hi):       # R saturated to the bound in floating point
        return
    assert abs(transformed_error(e, rho, sigma, positive)[0] - eta) <= 1e-6 * (1 + abs(eta))
    assert transformed_error(0.0, rho, sigma, positive) == 0.0
