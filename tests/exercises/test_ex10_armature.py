"""Public test of exercise 10 (identify), ``admit_course/exercises/ex10_armature.py``.

On the student's own arm: the torque the plant needs along the new motion, computed from the
plant's own parameters in the textbook form (``admit_course.grading.problems.two_link_torque``,
not a regressor), against the predicted one: per joint, the RMS of the difference within 1 % of
the RMS of the torque. A fit of notebook 10's regressor alone (no rotor columns) misses by 4 % or
more on every drawn arm. Points: 4.
"""
import numpy as np

from admit_course.grading.cases import Case, pytest_tests, satisfies
from admit_course.grading.problems import problem, two_link_torque

EX = "ex10_armature.predict_torque"


def predicts(rtol=0.01, motion=("q_new", "qd_new", "qdd_new")):
    """The predicted torque along ``motion`` is the plant's within ``rtol`` RMS, per joint."""
    def prop(inp, out):
        pred = np.asarray(out, dtype=float)
        q, qd, qdd = (np.asarray(inp[k], dtype=float) for k in motion)
        if pred.shape != q.shape:
            return f"the prediction has shape {pred.shape}, the motion {q.shape}"
        true = two_link_torque(inp["_plant"], inp["length"], inp["v_s"], q, qd, qdd)
        err = np.sqrt(np.mean((pred - true) ** 2, axis=0))
        scale = np.sqrt(np.mean(true**2, axis=0))
        if not np.all(err <= rtol * scale):
            return (f"RMS error per joint {np.round(err, 4).tolist()} N m, allowed {np.round(rtol * scale, 4).tolist()} "
                    f"({100 * rtol:g} % of the torque's RMS)")
        return None
    return prop


CASES = [
    Case(EX, "your arm: the torque along the new motion within 1 % RMS per joint", 4,
         lambda: [problem(EX, private=True)], satisfies(predicts()), kind="correct"),
]

test_public = pytest_tests(CASES)
