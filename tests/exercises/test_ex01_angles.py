"""Public tests of exercise 01 (``admit_course/exercises/ex01_angles.py``).

Tolerances: ``vector_angle`` within 1e-9 rad of a 50-digit mpmath evaluation of eq. (2) for
random vectors, 1e-7 rad for the known angles (they include 0-like and π cases, where an
arccos of the clipped cosine loses ~1.5e-8 rad: that answer is accepted);
``wrist_coefficients`` within 1e-9 of the null-space solution (either sign accepted), and
eqs. (3c), (3d) satisfied to 1e-9 (relative); ``plane_angle`` within 1e-9 rad of the angle
``b`` was built with (a scipy ``Rotation`` of ``a`` about the axis), any multiple of 2π apart
accepted. Points: 2 + 2 + 1, 2 + 1 and 2 + 2.
"""
import mpmath
import numpy as np
from scipy.spatial.transform import Rotation

from admit_course.grading.cases import Case, close, pytest_tests, raises, satisfies

mpmath.mp.dps = 50


def mp_angle(v1, v2):
    a = [mpmath.mpf(float(x)) for x in v1]
    b = [mpmath.mpf(float(x)) for x in v2]
    dot = sum(x * y for x, y in zip(a, b))
    na = mpmath.sqrt(sum(x * x for x in a))
    nb = mpmath.sqrt(sum(x * x for x in b))
    c = max(min(dot / (na * nb), mpmath.mpf(1)), mpmath.mpf(-1))
    return float(mpmath.acos(c))


def known():
    x, y = np.array([1.0, 0, 0]), np.array([0, 2.0, 0])
    return [dict(v1=x, v2=y), dict(v1=x, v2=np.array([1.0, 1.0, 0])),
            dict(v1=np.array([0.3, -0.2, 0.9]), v2=np.array([-0.3, 0.2, -0.9])),
            dict(v1=np.array([0.0, 0.0, 1.5]), v2=np.array([0.0, 3.0, 3.0]))]


def random_pairs(seed=101, n=20):
    rng = np.random.default_rng(seed)
    return [dict(v1=rng.normal(size=3), v2=rng.normal(size=3)) for _ in range(n)]


def wrist_inputs(seed=202, n=15):
    rng = np.random.default_rng(seed)
    return [dict(BI=rng.normal(size=3) * 0.1, BK=rng.normal(size=3) * 0.05,
                 AB=rng.normal(size=3) * 0.25) for _ in range(n)]


def wrist_oracle(BI, BK, AB):
    # null space of the 1x2 system [BI.AB, BK.AB] k = 0, then scaled by eq. (3d)
    _, _, vt = np.linalg.svd(np.array([[BI @ AB, BK @ AB]]))
    k = vt[-1]
    return tuple(k / np.linalg.norm(k[0] * BI + k[1] * BK))


def same_sign_as(actual, expected, inputs):
    a = np.asarray(actual, dtype=float)
    e = np.asarray(expected, dtype=float)
    return tuple(-a) if a.shape == e.shape and np.sum(a * e) < 0 else actual


def wrist_property(inp, out):
    k1, k2 = (float(v) for v in np.asarray(out, dtype=float).ravel()[:2])
    x5 = k1 * inp["BI"] + k2 * inp["BK"]
    if not (abs(np.linalg.norm(x5) - 1.0) <= 1e-9):
        return f"|X5| = {np.linalg.norm(x5)!r}, eq. (3d) needs 1"
    if not (abs(x5 @ inp["AB"]) <= 1e-9 * np.linalg.norm(inp["AB"])):
        return f"X5 . AB = {x5 @ inp['AB']!r}, eq. (3c) needs 0"
    return None


def rotated(seed=303, n=12, spread=3.0):
    """a, axis random; b = a rotated about the axis by a known angle, scaled, shifted along it."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        axis = rng.normal(size=3)
        u = axis / np.linalg.norm(axis)
        a = rng.normal(size=3)
        theta = float(rng.uniform(-spread, spread))
        b = Rotation.from_rotvec(theta * u).apply(a) * rng.uniform(0.2, 5) + rng.normal() * u
        out.append(dict(axis=axis * rng.uniform(0.1, 10), a=a, b=b, _theta=theta))
    return out


def wrap_onto(actual, expected, inputs):
    """Equivalent answers: an angle moved by a multiple of 2 pi onto the expected one."""
    a = np.asarray(actual, dtype=float)
    e = np.asarray(expected, dtype=float)
    return e + (a - e + np.pi) % (2 * np.pi) - np.pi


VA = "ex01_angles.vector_angle"
PA = "ex01_angles.plane_angle"
WK = "ex01_angles.wrist_coefficients"
CASES = [
    Case(VA, "known angles (pi/2, pi/4, pi, pi/4)", 2, known, close(mp_angle, atol=1e-7)),
    Case(VA, "random vectors against mpmath", 2, random_pairs, close(mp_angle, atol=1e-9)),
    Case(VA, "zero-length vector raises ValueError", 1,
         lambda: [dict(v1=np.zeros(3), v2=np.array([1.0, 0, 0]))], raises("ValueError")),
    Case(PA, "known rotations about the axis (scipy Rotation)", 2, rotated,
         close("_theta", atol=1e-9, equivalent=wrap_onto)),
    Case(PA, "a parallel to the axis raises ValueError", 1,
         lambda: [dict(axis=np.array([0, 0, 2.0]), a=np.array([0, 0, -1.0]), b=np.array([1.0, 0, 0]))],
         raises("ValueError")),
    Case(WK, "eqs. (3c) and (3d) hold", 2, wrist_inputs, satisfies(wrist_property)),
    Case(WK, "equals the null-space solution (either sign)", 2, wrist_inputs,
         close(wrist_oracle, atol=1e-9, rtol=1e-9, equivalent=same_sign_as)),
]

test_public = pytest_tests(CASES)
