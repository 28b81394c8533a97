"""Public tests of exercise 04 (``admit_course/exercises/ex04_admittance.py``).

Tolerance: 1e-12 + 1e-10 relative against the scheme written out in the docstring (semi-
implicit Euler, driven by ``τ_h = −τ̂_ext``); the static equilibrium ``K_d e = τ_h`` must be a fixed
point to 1e-12 (a property: its point comes with the scheme's).
Points: 2 + 1.
"""
import numpy as np

from admit_course.grading.cases import Case, close, pytest_tests


def scheme(e, ed, tau_h, M_d, D_d, K_d, dt):
    e_next, ed_next = [], []
    for i in range(len(e)):
        acc = (tau_h[i] - D_d[i] * ed[i] - K_d[i] * e[i]) / M_d[i]
        v = ed[i] + dt * acc
        ed_next.append(v)
        e_next.append(e[i] + dt * v)
    return np.array(e_next), np.array(ed_next)


def known():
    rng = np.random.default_rng(404)
    return [dict(e=rng.normal(size=2) * 0.1, ed=rng.normal(size=2), tau_h=rng.normal(size=2) * 5,
                 M_d=np.array([1.0, 0.5]), D_d=np.array([20.0, 5.0]), K_d=np.array([100.0, 30.0]),
                 dt=1e-3) for _ in range(5)]


def equilibrium():
    tau = np.array([3.0, -1.5])
    K = np.array([100.0, 30.0])
    return [dict(e=tau / K, ed=np.zeros(2), tau_h=tau, M_d=np.array([1.0, 0.5]),
                 D_d=np.array([20.0, 5.0]), K_d=K, dt=1e-3)]


AS = "ex04_admittance.admittance_step"
CASES = [
    Case(AS, "one step of the documented scheme", 2, known, close(scheme, rtol=1e-10)),
    Case(AS, "the static model K_d e = tau_h is a fixed point", 1, equilibrium,
         close(lambda e, ed, **kw: (e, ed), atol=1e-12), kind="property"),
]

test_public = pytest_tests(CASES)
