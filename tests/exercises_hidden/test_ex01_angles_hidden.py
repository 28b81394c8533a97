"""INSTRUCTOR-ONLY-HIDDEN-TESTS for exercise 01.

Tolerances: random and scaled vectors within 1e-9 rad of mpmath; (anti)parallel vectors within
1e-7 rad (an arccos-of-clipped-cosine answer loses ~1.5e-8 rad there and is accepted); wrist
coefficients as the public tests; plane angles near ±π within 1e-9 rad modulo 2π (an answer
in [0, 2π) is as right as one in (−π, π]). Points: 2 + 2 + 2 + 1, 2 + 1 + 1 + 1 and 2 + 1 + 2.
"""
import sys
from pathlib import Path

import numpy as np
from hypothesis import given, settings, strategies as st

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "exercises"))
from test_ex01_angles import (mp_angle, rotated, same_sign_as, wrap_onto, wrist_oracle,  # noqa: E402
                              wrist_property)

from admit_course.grading.cases import Case, close, pytest_tests, raises, satisfies  # noqa: E402

VA = "ex01_angles.vector_angle"
WK = "ex01_angles.wrist_coefficients"
PA = "ex01_angles.plane_angle"


def antisymmetric(inp, out):
    x = float(np.asarray(out, dtype=float))
    e = -inp["_theta"]
    d = (x - e + np.pi) % (2 * np.pi) - np.pi
    return None if abs(d) <= 1e-9 else f"angle(b, a) = {x}, expected -angle(a, b) = {e} (mod 2 pi)"


def swapped():
    return [dict(axis=d["axis"], a=d["b"], b=d["a"], _theta=d["_theta"], _neg_theta=-d["_theta"])
            for d in rotated(seed=1104)]


def bad_planes():
    return [dict(axis=np.zeros(3), a=np.array([1.0, 0, 0]), b=np.array([0, 1.0, 0])),
            dict(axis=np.array([0, 0, 1.0]), a=np.array([1.0, 0, 0]), b=np.array([0, 0, 3.0])),
            dict(axis=np.array([0, 0, 1.0]), a=np.array([np.nan, 0, 0]), b=np.array([0, 1.0, 0]))]


def scaled(seed=1101):
    rng = np.random.default_rng(seed)
    return [dict(v1=rng.normal(size=3) * 10.0 ** rng.uniform(-6, 6),
                 v2=rng.normal(size=3) * 10.0 ** rng.uniform(-6, 6)) for _ in range(25)]



def symmetric_right(inp, out):
    x = float(np.asarray(out, dtype=float))
    if not 0.0 <= x <= np.pi:
        return f"{x} not in [0, pi]"
    if abs(x - mp_angle(inp["v2"], inp["v1"])) > 1e-9:
        return f"{x} differs from angle(v2, v1) = {mp_angle(inp['v2'], inp['v1'])}"
    return None


def parallel():
    v = np.array([0.3, -1.2, 0.7])
    return [dict(v1=v, v2=3 * v), dict(v1=v, v2=-0.5 * v), dict(v1=v, v2=v + 1e-5),
            dict(v1=np.array([1.0, 0, 0]), v2=np.array([-1.0, 1e-9, 0]))]


def bad_vectors():
    return [dict(v1=np.array([np.nan, 0, 1.0]), v2=np.array([1.0, 0, 0])),
            dict(v1=np.array([1.0, 0]), v2=np.array([1.0, 0])),
            dict(v1=np.array([1.0, 2.0, 3.0]), v2=np.zeros(3))]


def wrist_scaled(seed=1102):
    rng = np.random.default_rng(seed)
    return [dict(BI=rng.normal(size=3) * 10.0 ** rng.uniform(-3, 1),
                 BK=rng.normal(size=3) * 10.0 ** rng.uniform(-3, 1),
                 AB=rng.normal(size=3) * 10.0 ** rng.uniform(-3, 1)) for _ in range(25)]


def wrist_degenerate():
    bi, bk = np.array([0.1, 0.0, 0.0]), np.array([0.0, 0.05, 0.0])
    return [dict(BI=bi, BK=bk, AB=np.array([0.0, 0.0, 0.3])),       # AB normal to the hand
            dict(BI=bi, BK=2 * bi, AB=np.array([0.2, 0.1, 0.0])),    # BI parallel to BK
            dict(BI=bi, BK=bk, AB=np.array([np.nan, 0.0, 0.3]))]


CASES = [
    Case(VA, "vectors scaled over 12 decades", 2, scaled, close(mp_angle, atol=1e-9)),
    Case(VA, "(anti)parallel and nearly parallel vectors", 2, parallel, close(mp_angle, atol=1e-7)),
    Case(VA, "NaN, wrong shape, zero vector raise ValueError", 2, bad_vectors, raises("ValueError")),
    Case(VA, "symmetric, in [0, pi], and right", 1, scaled, satisfies(symmetric_right)),
    Case(PA, "angles near +-pi (wrapping by 2 pi accepted)", 2,
         lambda: rotated(seed=1103, n=20, spread=np.pi - 1e-6), close("_theta", atol=1e-9, equivalent=wrap_onto)),
    Case(PA, "swapped planes: the angle back, -theta (wrapping by 2 pi accepted)", 1, swapped,
         close("_neg_theta", atol=1e-9, equivalent=wrap_onto)),
    Case(PA, "swapping the planes flips the sign", 1, swapped, satisfies(antisymmetric)),
    Case(PA, "zero axis, a vector along the axis, NaN raise ValueError", 1, bad_planes,
         raises("ValueError")),
    Case(WK, "scaled inputs: eqs. (3c), (3d) hold", 2, wrist_scaled, satisfies(wrist_property)),
    Case(WK, "scaled inputs: null-space solution (either sign)", 1, wrist_scaled,
         close(wrist_oracle, rtol=1e-7, atol=0.0, equivalent=same_sign_as, rel_to_max=True)),
    Case(WK, "degenerate or NaN input raises ValueError", 2, wrist_degenerate, raises("ValueError")),
]

test_hidden = pytest_tests(CASES)

vec = st.lists(st.floats(-1e3, 1e3, allow_nan=False), min_size=3, max_size=3).map(np.array)


@settings(max_examples=60, deadline=None)
@given(vec, vec)
def test_reference_angle_symmetric_and_bounded(a, b):
    from admit_course.exercises.ex01_angles import vector_angle

    if np.linalg.norm(a) < 1e-3 or np.linalg.norm(b) < 1e-3:
        return
    x = vector_angle(a, b)
    assert 0.0 <= x <= np.pi
    assert abs(x - vector_angle(b, a)) <= 1e-12
    assert abs(x - mp_angle(a, b)) <= 1e-7
