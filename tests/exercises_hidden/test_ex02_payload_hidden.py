"""INSTRUCTOR-ONLY-HIDDEN-TESTS for exercise 02 (identify).

The student's plant under a torque they did not see (1.3 times the amplitude, 0.7 times the
period), and two more plants of the same id: the identified payload replays the run within 1 %
RMS, and it is the plant's own within 1 % (+ 5 g). Points: 2 + 2 + 1.
"""
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "exercises"))
from test_ex02_payload import EX, replays  # noqa: E402

from admit_course.grading.cases import Case, pytest_tests, raises, satisfies  # noqa: E402
from admit_course.grading.problems import problem  # noqa: E402


def runs():
    return [problem(EX, private=True)] + [problem(EX, salt=f"hidden-{i}", private=True) for i in (1, 2)]


def plants_mass(inp, out):
    m = float(np.asarray(out, dtype=float).ravel()[0])
    if not (abs(m - inp["_payload"]) <= 0.01 * inp["_payload"] + 0.005):
        return f"identified {m:.4g} kg, the plant carries {inp['_payload']:.4g} kg"
    return None


def bad():
    p = problem(EX)
    short = {**p, "t": p["t"][:2], "q": p["q"][:2], "qd": p["qd"][:2], "tau": p["tau"][:2]}
    nan = {**p, "q": np.where(np.arange(p["q"].size) == 5, np.nan, p["q"])}
    back = {**p, "t": p["t"][::-1].copy()}
    odd = {**p, "tau": p["tau"][:-1]}
    return [short, nan, back, odd]


CASES = [
    Case(EX, "another torque on your plant: the payload replays it", 2, runs,
         satisfies(replays(1.3, 0.7)), kind="correct"),
    Case(EX, "your plant and two more: the plant's own payload", 2, runs, satisfies(plants_mass),
         kind="correct"),
    Case(EX, "too short, NaN, t decreasing, lengths differ raise ValueError", 1, bad,
         raises("ValueError")),
]

test_hidden = pytest_tests(CASES)
