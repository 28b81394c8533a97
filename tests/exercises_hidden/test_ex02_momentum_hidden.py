"""INSTRUCTOR-ONLY-HIDDEN-TESTS for exercise 02.

Tolerances: against the momentum derivative of a two-link arm, ``ṗ = Ṁ q̇ + M q̈`` with
``Ṁ`` by central differences (h = 1e-6) and ``M q̈ = τ − C q̇ − G`` (eq. 4, τ_ext = 0):
1e-6 relative; other random inputs 1e-10 relative. Points: 3 + 1 + 2.
"""
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "exercises"))
from test_ex02_momentum import loop_oracle, random_inputs  # noqa: E402

from admit_course.grading.cases import Case, close, pytest_tests, raises  # noqa: E402

A, B, C0, G1, G2 = 2.3, 0.6, 0.4, 15.0, 4.0   # two-link arm constants


def M(q):
    c = np.cos(q[1])
    return np.array([[A + 2 * B * c, C0 + B * c], [C0 + B * c, C0]])


def Cmat(q, qd):
    s = np.sin(q[1])
    return np.array([[-B * s * qd[1], -B * s * (qd[0] + qd[1])], [B * s * qd[0], 0.0]])


def Gvec(q):
    return np.array([G1 * np.cos(q[0]) + G2 * np.cos(q[0] + q[1]), G2 * np.cos(q[0] + q[1])])


def two_link(seed=1201, count=10):
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(count):
        q, qd, tau = rng.uniform(-3, 3, 2), rng.uniform(-2, 2, 2), rng.uniform(-20, 20, 2)
        out.append(dict(tau=tau, C=Cmat(q, qd), qd=qd, G=Gvec(q), _q=q))
    return out


def pdot_oracle_all(inputs, outputs):
    from admit_course.grading.cases import assert_close

    for k, (full, out) in enumerate(zip(two_link(), outputs)):
        q, qd = full["_q"], full["qd"]
        h = 1e-6
        Mdot = (M(q + h * qd) - M(q - h * qd)) / (2 * h)
        pdot = Mdot @ qd + (full["tau"] - Cmat(q, qd) @ qd - Gvec(q))   # eq. (6) with eq. (4)
        assert_close(out, pdot, rtol=1e-6, atol=1e-6, what=f"call {k}")


def strip(fn):
    return lambda: [{k: v for k, v in d.items() if not k.startswith("_")} for d in fn()]


def bad():
    ok = dict(tau=np.ones(2), C=np.eye(2), qd=np.ones(2), G=np.ones(2))
    return [dict(ok, C=np.eye(3)), dict(ok, qd=np.ones(3)), dict(ok, G=np.array([1.0, np.nan]))]


MI = "ex02_momentum.momentum_input"
CASES = [
    Case(MI, "equals the momentum derivative of a two-link arm (no q-ddot)", 3, strip(two_link),
         pdot_oracle_all),
    Case(MI, "3 joints, other random inputs", 1, lambda: random_inputs(seed=1202, n=3),
         close(loop_oracle, rtol=1e-10)),
    Case(MI, "inconsistent shapes or NaN raise ValueError", 2, bad, raises("ValueError")),
]

test_hidden = pytest_tests(CASES)


def test_two_link_model_is_christoffel():
    # the fixture itself: Mdot = C + C^T (eq. 8)
    rng = np.random.default_rng(0)
    q, qd = rng.normal(size=2), rng.normal(size=2)
    h = 1e-6
    Mdot = (M(q + h * qd) - M(q - h * qd)) / (2 * h)
    np.testing.assert_allclose(Mdot, Cmat(q, qd) + Cmat(q, qd).T, atol=1e-8)
