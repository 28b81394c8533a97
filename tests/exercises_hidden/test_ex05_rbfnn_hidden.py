"""INSTRUCTOR-ONLY-HIDDEN-TESTS for exercise 05.

Tolerances as the public tests (1e-9 / 1e-10 relative); outputs must be finite, in [0, 1],
and equivariant under a permutation of the nodes (exact to 1e-15). Points: 2 + 1 + 1 + 2 and
2 + 2 (both ungraded warm-ups).

``smallest_leak`` (graded): the public test's check for two more problems drawn from the
student id (salts ``hidden-1``, ``hidden-2``). Points: 2 + 1.
"""
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "exercises"))
from test_ex05_rbfnn import SL, basis_oracle, leak_bounds, update_oracle  # noqa: E402

from admit_course.grading.cases import Case, close, pytest_tests, raises, satisfies  # noqa: E402
from admit_course.grading.students import student_rng  # noqa: E402


def four_d(seed=1501, count=6):
    rng = np.random.default_rng(seed)
    return [dict(z=rng.uniform(-2, 2, 4), centres=rng.uniform(-2, 2, (81, 4)),
                 widths=rng.uniform(0.2, 3, 81)) for _ in range(count)]


def far_away():
    c = np.array([[0.0, 0.0], [1.0, 1.0]])
    return [dict(z=np.array([1e3, -1e3]), centres=c, widths=np.array([0.5, 0.5]))]


def in_unit(inp, out):
    s = np.asarray(out, dtype=float)
    ok = s.shape == (len(inp["widths"]),) and np.all(np.isfinite(s)) and np.all((0 <= s) & (s <= 1))
    return None if ok else f"S = {s} must be finite, in [0, 1], shape ({len(inp['widths'])},)"


def bad_basis():
    c = np.zeros((3, 2))
    return [dict(z=np.zeros(2), centres=c, widths=np.array([1.0, 0.0, 1.0])),
            dict(z=np.zeros(3), centres=c, widths=np.ones(3)),
            dict(z=np.zeros(2), centres=c, widths=np.ones(2)),
            dict(z=np.array([np.nan, 0.0]), centres=c, widths=np.ones(3))]


def big_update(seed=None, count=4):
    rng = np.random.default_rng(seed) if seed is not None else student_rng(WU, "hidden")
    return [dict(W=rng.normal(size=(50, 7)), S=rng.uniform(size=50), e_v=rng.normal(size=7),
                 theta=float(rng.uniform(1, 100)), gamma=float(rng.uniform(1e-3, 1)),
                 dt=float(rng.uniform(1e-4, 1e-2))) for _ in range(count)]


def bad_update():
    ok = dict(W=np.zeros((4, 2)), S=np.ones(4), e_v=np.ones(2), theta=1.0, gamma=0.1, dt=1e-3)
    return [dict(ok, theta=0.0), dict(ok, gamma=-1.0), dict(ok, dt=0.0), dict(ok, S=np.ones(3)),
            dict(ok, e_v=np.ones(3))]


GB = "ex05_rbfnn.gaussian_basis"
WU = "ex05_rbfnn.weight_update"
CASES = [
    Case(GB, "4-D input, 81 nodes", 2, four_d, close(basis_oracle, rtol=1e-9)),
    Case(GB, "far from every centre: against scipy (0 underflows)", 1, far_away,
         close(basis_oracle, rtol=1e-9), kind="property"),
    Case(GB, "far from every centre: finite, in [0, 1]", 1, far_away, satisfies(in_unit)),
    Case(GB, "width <= 0, shape mismatch, NaN raise ValueError", 2, bad_basis, raises("ValueError")),
    Case(WU, "50 nodes x 7 joints, random gains", 2, big_update, close(update_oracle, rtol=1e-10)),
    Case(WU, "theta, gamma, dt <= 0 or shape mismatch raise ValueError", 2, bad_update,
         raises("ValueError")),
]

from admit_course.grading.problems import problem  # noqa: E402

CASES += [
    Case(SL, "another arm and offset", 2, lambda: [problem(SL, salt="hidden-1")], satisfies(leak_bounds), kind="correct"),
    Case(SL, "a third arm and offset", 1, lambda: [problem(SL, salt="hidden-2")], satisfies(leak_bounds), kind="correct"),
]

test_hidden = pytest_tests(CASES)


from hypothesis import given, settings, strategies as st  # noqa: E402


@settings(max_examples=40, deadline=None)
@given(st.integers(1, 4), st.integers(1, 30), st.integers(0, 2**31 - 1))
def test_reference_basis_in_unit_interval_and_one_at_centres(m, l, seed):
    from admit_course.exercises.ex05_rbfnn import gaussian_basis

    rng = np.random.default_rng(seed)
    c, w = rng.uniform(-3, 3, (l, m)), rng.uniform(0.05, 3, l)
    s = gaussian_basis(rng.uniform(-5, 5, m), c, w)
    assert s.shape == (l,) and np.all((0 <= s) & (s <= 1))
    assert gaussian_basis(c[0], c, w)[0] == 1.0
