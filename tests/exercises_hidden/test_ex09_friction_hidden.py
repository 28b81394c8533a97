"""INSTRUCTOR-ONLY-HIDDEN-TESTS for exercise 09 (identify).

Tolerances as the public tests: a joint without Coulomb friction (the bound ``F_c >= 0`` is
active: clipping the unconstrained fit is not the constrained one), another arm (friction,
load, observer rate), and the validation run of another plant. Points: 2 + 1 + 1 + 2.
"""
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "exercises"))
from test_ex09_friction import lsq_oracle, removes_friction, run_inputs  # noqa: E402

from admit_course.grading.cases import Case, close, pytest_tests, raises, satisfies  # noqa: E402

OTHER = dict(viscous=(0.3, 1.2), coulomb=(0.9, 0.2), bias=(-0.3, 0.05), observer_rate=50.0)


def bad():
    qd, res = np.ones((10, 2)) * np.linspace(-1, 1, 10)[:, None], np.zeros((10, 2))
    return [dict(qd=qd, residual=res[:, :1], v_s=0.02), dict(qd=qd, residual=res, v_s=0.0),
            dict(qd=qd, residual=np.where(res == 0, np.nan, res), v_s=0.02),
            dict(qd=qd[:, 0], residual=res[:, 0], v_s=0.02),
            dict(qd=qd, residual=res, v_s=0.02, min_speed=5.0),
            dict(qd=qd, residual=res, v_s=0.02, min_speed=-1.0)]


FF = "ex09_friction.fit_friction"
CASES = [
    Case(FF, "no Coulomb friction on joint 2: the bound is active", 2, lambda: [run_inputs(2)],
         close(lsq_oracle, rtol=1e-5, atol=1e-6, rel_to_max=True)),
    Case(FF, "another arm (friction, load, observer)", 1,
         lambda: [run_inputs(s, **OTHER) for s in (21, 22)],
         close(lsq_oracle, rtol=1e-5, atol=1e-6, rel_to_max=True)),
    Case(FF, "another arm: the model removes the friction from a validation run", 1,
         lambda: [run_inputs(21, **OTHER)], satisfies(removes_friction)),
    Case(FF, "shapes, v_s <= 0, NaN, too few samples, min_speed < 0 raise ValueError", 2, bad,
         raises("ValueError")),
]

test_hidden = pytest_tests(CASES)


def test_seed_2_has_an_active_bound():
    d = run_inputs(2)
    v = d["qd"][:, 1]
    X = np.column_stack([v, np.tanh(v / d["v_s"]), np.ones_like(v)])
    unconstrained = np.linalg.lstsq(X, d["residual"][:, 1], rcond=None)[0]
    assert unconstrained[1] < 0 and lsq_oracle(d["qd"], d["residual"], d["v_s"])[1][1] <= 1e-12
