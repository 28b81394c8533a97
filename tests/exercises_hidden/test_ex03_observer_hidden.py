"""INSTRUCTOR-ONLY-HIDDEN-TESTS for exercise 03.

Tolerances: ARE residual of eq. (16) below 1e-8 relative to ``‖Q‖ + ‖P‖²/r``; ``P``
symmetric (1e-9 relative) positive definite; ``A − L C`` Hurwitz. Points: 2 + 1 + 1 + 2.
"""
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "exercises"))
from test_ex03_observer import scipy_oracle  # noqa: E402

from admit_course.grading.cases import Case, close, pytest_tests, raises, satisfies  # noqa: E402


def wide(seed=1301, count=12):
    rng = np.random.default_rng(seed)
    return [dict(a_tau=float(-10.0 ** rng.uniform(-3, 1)) if i % 2 else 0.0,
                 q_tau=float(10.0 ** rng.uniform(-1, 6)), r=float(10.0 ** rng.uniform(-6, 0)))
            for i in range(count)]


def parts(out):
    if not isinstance(out, tuple) or len(out) != 2:
        raise AssertionError(f"expected (L, P), got {out!r}")
    return np.asarray(out[0], dtype=float).ravel(), np.asarray(out[1], dtype=float)


def residual(inp, out):
    L, P = parts(out)
    A = np.array([[0.0, -1.0], [0.0, inp["a_tau"]]])
    C = np.array([[1.0, 0.0]])
    Q = np.diag([0.0, inp["q_tau"]])
    res = A @ P + P @ A.T - P @ C.T @ C @ P / inp["r"] + Q
    scale = inp["q_tau"] + np.max(np.abs(P)) ** 2 / inp["r"]
    if not (np.max(np.abs(res)) <= 1e-8 * scale):
        return f"ARE residual {np.max(np.abs(res)):.3g} (scale {scale:.3g})"
    if not (np.max(np.abs(P - P.T)) <= 1e-9 * np.max(np.abs(P))):
        return "P is not symmetric"
    if not (np.min(np.linalg.eigvalsh(0.5 * (P + P.T))) > 0):
        return "P is not positive definite"
    return None


def hurwitz(inp, out):
    L, P = parts(out)
    A = np.array([[0.0, -1.0], [0.0, inp["a_tau"]]])
    ev = np.linalg.eigvals(A - np.outer(L, [1.0, 0.0]))
    return None if np.all(ev.real < 0) else f"observer poles {np.round(ev, 3)} not all stable"


def bad():
    return [dict(a_tau=0.5, q_tau=1.0, r=1e-3), dict(a_tau=0.0, q_tau=0.0, r=1e-3),
            dict(a_tau=0.0, q_tau=-1.0, r=1e-3), dict(a_tau=0.0, q_tau=1.0, r=0.0),
            dict(a_tau=float("nan"), q_tau=1.0, r=1e-3)]


RG = "ex03_observer.riccati_gain"
CASES = [
    Case(RG, "wide parameter range against scipy", 2, wide,
         close(scipy_oracle, rtol=1e-6, rel_to_max=True)),
    Case(RG, "P solves eq. (16), symmetric positive definite", 1, wide, satisfies(residual)),
    Case(RG, "observer poles of A - L C stable", 1, wide, satisfies(hurwitz)),
    Case(RG, "a_tau > 0, q_tau <= 0, r <= 0, NaN raise ValueError", 2, bad, raises("ValueError")),
]

test_hidden = pytest_tests(CASES)


from hypothesis import given, settings, strategies as st  # noqa: E402


@settings(max_examples=40, deadline=None)
@given(st.floats(-50, 0), st.floats(1e-2, 1e8), st.floats(1e-6, 10))
def test_reference_solves_the_are_everywhere(a_tau, q_tau, r):
    from admit_course.exercises.ex03_observer import riccati_gain

    out = riccati_gain(a_tau, q_tau, r)
    inp = dict(a_tau=a_tau, q_tau=q_tau, r=r)
    assert residual(inp, out) is None
    assert hurwitz(inp, out) is None
