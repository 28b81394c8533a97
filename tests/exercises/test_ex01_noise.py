"""Public test of exercise 01 (predict), ``admit_course/exercises/ex01_noise.py``.

On the student's own arm (``problems.problem("ex01_noise.angle_jitter")``): the predicted
standard deviation against a Monte Carlo of 40 000 noisy skeletons (eq. (2) evaluated with
numpy's arccos of the normalised dot product), within 5 % (the sampling error of the standard
deviation is 0.4 %, the second-order terms under 1 % for the drawn lengths and jitters).
Points: 4.
"""
import numpy as np

from admit_course.grading.cases import Case, pytest_tests, satisfies
from admit_course.grading.problems import problem

EX = "ex01_noise.angle_jitter"


def monte_carlo(length_a, length_b, angle, sigma, n=40000, seed=11):
    rng = np.random.default_rng(seed)
    A = np.zeros(3)
    B = np.array([length_a, 0.0, 0.0])
    C = length_b * np.array([np.cos(angle), np.sin(angle), 0.0])
    u = B + rng.normal(0, sigma, (n, 3)) - (A + (dA := rng.normal(0, sigma, (n, 3))))
    v = C + rng.normal(0, sigma, (n, 3)) - (A + dA)
    c = np.sum(u * v, 1) / np.linalg.norm(u, axis=1) / np.linalg.norm(v, axis=1)
    return float(np.std(np.arccos(np.clip(c, -1, 1))))


def matches_monte_carlo(n, rtol):
    def prop(inp, out):
        got = float(np.asarray(out, dtype=float).ravel()[0])
        mc = monte_carlo(inp["length_a"], inp["length_b"], inp["angle"], inp["sigma"], n=n)
        if not (abs(got - mc) <= rtol * mc):
            return f"predicted {got:.5g} rad, {n} noisy skeletons give {mc:.5g} rad"
        return None
    return prop


CASES = [
    Case(EX, "your arm: the prediction against 40 000 noisy skeletons", 4,
         lambda: [problem(EX)], satisfies(matches_monte_carlo(40000, 0.05)), kind="correct"),
]

test_public = pytest_tests(CASES)
