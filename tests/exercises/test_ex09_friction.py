"""Public tests of exercise 09 (identify), ``admit_course/exercises/ex09_friction.py``.

Data: no-contact runs of ``admit_course.grading.plants.friction_run`` (a two-joint arm with
friction and a load, its observer's residual). Tolerances: ``(F_v, F_c, b)`` within 1e-6 + 1e-5
relative (to the largest of each) of scipy's bounded least squares (``lsq_linear``) on the same
samples; the fitted model, subtracted from the residual of another run of the same arm, leaves
at most 25 % of its rms. The arm (friction, load) and its run are drawn from the student id. Points: 2 + 1 + 1.
"""
import numpy as np
from scipy.optimize import lsq_linear

from admit_course.grading import plants
from admit_course.grading.cases import Case, close, pytest_tests, satisfies
from admit_course.grading.students import student_rng


def lsq_oracle(qd, residual, v_s, min_speed=0.0):
    cols = []
    for j in range(qd.shape[1]):
        keep = np.abs(qd[:, j]) >= min_speed
        v = qd[keep, j]
        X = np.column_stack([v, np.tanh(v / v_s), np.ones_like(v)])
        cols.append(lsq_linear(X, residual[keep, j], bounds=([0, 0, -np.inf], [np.inf] * 3),
                               tol=1e-12).x)
    F = np.array(cols).T
    return F[0], F[1], F[2]


def run_inputs(seed, min_speed=None, **plant):
    d = plants.friction_run(seed=seed, **plant)
    inp = dict(qd=d["qd"], residual=d["residual"], v_s=d["v_s"], _seed=seed, _plant=plant)
    if min_speed is not None:
        inp["min_speed"] = min_speed
    return inp


def student_arm(salt=""):
    """The student's arm: friction, load and the run's seed drawn from the student id."""
    rng = student_rng("ex09_friction.fit_friction", salt)
    r3 = lambda lo, hi: tuple(round(float(x), 3) for x in rng.uniform(lo, hi, 2))  # noqa: E731
    return dict(seed=int(rng.integers(2**31)), viscous=r3(0.2, 1.2), coulomb=r3(0.1, 0.9),
                bias=tuple(round(float(x), 3) for x in rng.uniform(-0.3, 0.3, 2)))


def student_inputs(min_speed=None, salt=""):
    arm = student_arm(salt)
    return run_inputs(arm.pop("seed"), min_speed=min_speed, **arm)


def removes_friction(inp, out):
    F_v, F_c, b = (np.asarray(x, dtype=float) for x in out)
    val = plants.friction_run(seed=inp["_seed"] + 100, **inp["_plant"])
    for j in range(val["qd"].shape[1]):
        raw = val["residual"][:, j]
        left = raw - plants.friction_torque(val["qd"][:, j], F_v[j], F_c[j], val["v_s"]) - b[j]
        ratio = np.sqrt(np.mean(left**2)) / np.sqrt(np.mean(raw**2))
        if not (ratio <= 0.25):
            return f"joint {j}: the model leaves {100 * ratio:.0f} % of the residual's rms"
    return None


FF = "ex09_friction.fit_friction"
CASES = [
    Case(FF, "your arm's no-contact run, against bounded least squares", 2, lambda: [student_inputs()],
         close(lsq_oracle, rtol=1e-5, atol=1e-6, rel_to_max=True)),
    Case(FF, "the fitted model removes the friction from another run", 1, lambda: [student_inputs()],
         satisfies(removes_friction)),
    Case(FF, "min_speed leaves the slow samples out", 1, lambda: [student_inputs(0.05, "slow")],
         close(lsq_oracle, rtol=1e-5, atol=1e-6, rel_to_max=True)),
]

test_public = pytest_tests(CASES)
