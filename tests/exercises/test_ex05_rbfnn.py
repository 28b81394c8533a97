"""Public tests of exercise 05 (``admit_course/exercises/ex05_rbfnn.py``).

Tolerances: ``gaussian_basis`` within 1e-12 + 1e-9 relative of
``exp(-cdist(z, centres)**2 / widths**2)`` (scipy); ``weight_update`` within 1e-12 + 1e-10
relative of the einsum form of eq. (40) (sign corrected, errata E5.5). Points: 1 + 2 and 1 + 2.
"""
import numpy as np
from scipy.spatial.distance import cdist

from admit_course.grading.cases import Case, close, pytest_tests
from admit_course.grading.students import student_rng


def basis_oracle(z, centres, widths):
    return np.exp(-cdist(z[None, :], centres, "sqeuclidean")[0] / widths**2)


def at_centre():
    c = np.array([[0.0, 0.0], [1.0, -1.0], [0.5, 2.0]])
    return [dict(z=c[1].copy(), centres=c, widths=np.array([1.0, 0.7, 2.0]))]


def random_basis(seed=505, count=8):
    rng = np.random.default_rng(seed)
    return [dict(z=rng.uniform(-1, 1, size=2), centres=rng.uniform(-1, 1, size=(25, 2)),
                 widths=rng.uniform(0.3, 1.5, size=25)) for _ in range(count)]


def update_oracle(W, S, e_v, theta, gamma, dt):
    # eq. (40) with the regressor sign corrected (errata E5.5)
    return W - dt * theta * (np.einsum("i,j->ij", S, e_v) + gamma * W)


def zero_error():
    rng = student_rng(WU, "zero")
    return [dict(W=rng.normal(size=(9, 2)), S=rng.uniform(size=9), e_v=np.zeros(2),
                 theta=20.0, gamma=0.1, dt=1e-3)]


def random_update(seed=None, count=8):
    rng = np.random.default_rng(seed) if seed is not None else student_rng(WU, "random")
    return [dict(W=rng.normal(size=(16, 2)), S=rng.uniform(size=16), e_v=rng.normal(size=2),
                 theta=float(rng.uniform(1, 50)), gamma=float(rng.uniform(0.01, 1)), dt=1e-3)
            for _ in range(count)]


GB = "ex05_rbfnn.gaussian_basis"
WU = "ex05_rbfnn.weight_update"
CASES = [
    Case(GB, "equals 1 at its own centre", 1, at_centre, close(basis_oracle, rtol=1e-9)),
    Case(GB, "random inputs against scipy cdist", 2, random_basis, close(basis_oracle, rtol=1e-9)),
    Case(WU, "zero error: weights decay by (1 - dt theta gamma)", 1, zero_error,
         close(lambda W, theta, gamma, dt, **kw: W * (1 - dt * theta * gamma), rtol=1e-10)),
    Case(WU, "random inputs against the einsum form", 2, random_update,
         close(update_oracle, rtol=1e-10)),
]

test_public = pytest_tests(CASES)
