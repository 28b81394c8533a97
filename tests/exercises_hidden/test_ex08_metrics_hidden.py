"""INSTRUCTOR-ONLY-HIDDEN-TESTS for exercise 08.

Exact expectations on short hand-made signals (1e-12); an error that never settles gives
``inf`` (not NaN). Points: 1 + 1 + 1 + 1 + 2.
"""
import numpy as np

from admit_course.grading.cases import Case, close, pytest_tests, raises

T = np.arange(6) * 0.1


def hand_made():
    return [dict(t=T, e=np.array([1.0, 0.5, -0.2, 0.1, 0.01, 0.0]), _expected=(20.0, 0.4)),
            dict(t=T, e=np.array([-2.0, -1.0, 0.5, -0.05, 0.0, 0.0]), _expected=(25.0, 0.3))]


def never():
    return [dict(t=T, e=np.array([1.0, 0.9, 0.8, 0.7, 0.6, 0.5]), _expected=(0.0, float("inf")))]


def at_once():
    return [dict(t=T, e=np.array([0.02, 0.01, 0.0, 0.0, 0.0, 0.01]), band=0.99, _expected=(0.0, 0.1))]


def other_band():
    return [dict(t=T, e=np.array([1.0, 0.9, 0.8, 0.7, 0.6, 0.5]), band=0.6, _expected=(0.0, 0.4))]


def bad():
    return [dict(t=T, e=np.zeros(6)), dict(t=T[::-1], e=np.ones(6)), dict(t=T, e=np.ones(5)),
            dict(t=T, e=np.ones(6), band=0.0), dict(t=T, e=np.ones(6), band=1.5),
            dict(t=np.array([0.0]), e=np.array([1.0]))]


EM = "ex08_metrics.error_metrics"
CASES = [
    Case(EM, "hand-made signals: 20 % and 25 % overshoot (both signs)", 1, hand_made,
         close("_expected", rtol=0.0, atol=1e-12)),
    Case(EM, "never settles: settling time inf", 1, never,
         close("_expected", rtol=0.0, atol=1e-12), kind="property"),
    Case(EM, "wide band: settled from the second sample", 1, at_once,
         close("_expected", rtol=0.0, atol=1e-12)),
    Case(EM, "band 0.6 honoured (|e| <= band |e0| counts as inside)", 1, other_band,
         close("_expected", rtol=0.0, atol=1e-12)),
    Case(EM, "e[0] = 0, t not increasing, shapes, band outside (0, 1), N < 2 raise ValueError",
         2, bad, raises("ValueError")),
]

test_hidden = pytest_tests(CASES)
