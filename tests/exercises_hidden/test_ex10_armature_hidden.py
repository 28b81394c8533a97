"""INSTRUCTOR-ONLY-HIDDEN-TESTS for exercise 10 (identify).

Two more arms of the same id (their own runs and motions): the predicted torque within 1 % RMS
per joint of the plant's (textbook form); on the student's arm, the excitation run's own motion
predicted within 1 % of its noise-free torque; bad inputs. Points: 2 + 1 + 1.
"""
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "exercises"))
from test_ex10_armature import EX, predicts  # noqa: E402

from admit_course.grading.cases import Case, pytest_tests, raises, satisfies  # noqa: E402
from admit_course.grading.problems import problem  # noqa: E402


def more_arms():
    return [problem(EX, salt=f"hidden-{i}", private=True) for i in (1, 2)]


def own_motion():
    p = problem(EX, private=True)
    return [{**p, "q_new": p["q"], "qd_new": p["qd"], "qdd_new": p["qdd"]}]


def bad():
    p = problem(EX)
    short = {**p, **{k: p[k][:5] for k in ("q", "qd", "qdd", "tau")}}
    nan = {**p, "tau": np.where(np.arange(p["tau"].size).reshape(p["tau"].shape) == 7, np.nan, p["tau"])}
    shape = {**p, "q_new": p["q_new"][:, :1]}
    odd = {**p, "tau": p["tau"][:-1]}
    negative = {**p, "length": -0.3}
    return [short, nan, shape, odd, negative]


CASES = [
    Case(EX, "two more arms: the torque along their new motions within 1 % RMS", 2, more_arms,
         satisfies(predicts()), kind="correct"),
    Case(EX, "your arm: the excitation's own motion, against its noise-free torque", 1, own_motion,
         satisfies(predicts()), kind="correct"),
    Case(EX, "too short, NaN, a one-joint motion, lengths differ, length < 0 raise ValueError", 1, bad,
         raises("ValueError")),
]

test_hidden = pytest_tests(CASES)
