"""INSTRUCTOR-ONLY-HIDDEN-TESTS for exercise 09 (identify).

Tolerances as the public tests: two more arms of the same id (friction, load, observer rate),
one arm without Coulomb friction on joint 2 (the bound ``F_c >= 0`` is active), and bad inputs.
Points: 2 + 1 + 1.
"""
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "exercises"))
from test_ex09_friction import FF, plants_friction  # noqa: E402

from admit_course.grading import plants  # noqa: E402
from admit_course.grading.cases import Case, pytest_tests, raises, satisfies  # noqa: E402
from admit_course.grading.problems import problem  # noqa: E402


def more_arms():
    return [problem(FF, salt=f"hidden-{i}", private=True) for i in (1, 2)]


def no_coulomb():
    p = problem(FF, salt="hidden-3", private=True)
    coulomb = (float(p["_coulomb"][0]), 0.0)
    d = plants.friction_run(seed=int(p["_seed"]), viscous=tuple(map(float, p["_viscous"])), coulomb=coulomb,
                            bias=tuple(map(float, p["_bias"])), observer_rate=float(p["observer_rate"]),
                            v_s=float(p["v_s"]))
    return [{**p, "qd": d["qd"], "residual": d["residual"], "_coulomb": np.array(coulomb)}]


def bad():
    qd, res = np.ones((20, 2)) * np.linspace(-1, 1, 20)[:, None], np.zeros((20, 2))
    ok = dict(v_s=0.02, dt=0.002, observer_rate=40.0)
    return [dict(qd=qd, residual=res[:, :1], **ok), {**dict(qd=qd, residual=res, **ok), "v_s": 0.0},
            dict(qd=qd, residual=np.where(res == 0, np.nan, res), **ok),
            dict(qd=qd[:, 0], residual=res[:, 0], **ok), {**dict(qd=qd, residual=res, **ok), "dt": -1.0},
            {**dict(qd=qd, residual=res, **ok), "observer_rate": 0.0}, dict(qd=qd[:5], residual=res[:5], **ok)]


CASES = [
    Case(FF, "two more arms: their own F_v, F_c, b", 2, more_arms, satisfies(plants_friction), kind="correct"),
    Case(FF, "no Coulomb friction on joint 2: the bound F_c >= 0 is active", 1, no_coulomb,
         satisfies(plants_friction), kind="correct"),
    Case(FF, "shapes, v_s, dt or observer_rate <= 0, NaN, too few samples raise ValueError", 1, bad,
         raises("ValueError")),
]

test_hidden = pytest_tests(CASES)
